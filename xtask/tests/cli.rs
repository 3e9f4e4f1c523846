//! The command line as a user runs it.

mod common;

use common::{assert_failed, assert_succeeded, fail, json, succeed, xtask};

#[test]
fn adapt_dmp_json_and_csv() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("a.csv");
    let png = dir.path().join("a.png");
    let v = json(&[
        "adapt",
        "--model",
        "dmp",
        "--letter",
        "A",
        "--start",
        "-3,-12",
        "--end",
        "12,-2",
        "--kh",
        "2000",
        "--lambda",
        "1e-4",
        "--json",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    assert_eq!(v["model"], "dmp");
    assert_eq!(v["dim"], 2);
    assert_eq!(v["n_points"], 200);
    assert_eq!(v["theta"]["k_h"], 2000.0);
    assert!(v["constraint_errors"]["end"].as_f64().unwrap() < 0.1);
    assert!(v["costs"]["mse"].as_f64().unwrap() > 0.0);
    assert!(v["costs"]["frechet"].as_f64().unwrap() > 0.0);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert!(text.starts_with("t,x,y,vx,vy\n"));
    assert_eq!(text.lines().count(), 201);
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);
}

/// `--dmp-scaling`: similarity by default; at the demo's own endpoints both scalings reproduce
/// the demo; at new ones they differ; a bad value is refused with the choices named.
#[test]
fn adapt_dmp_with_similarity_scaling() {
    let base = [
        "adapt", "--model", "dmp", "--letter", "A", "--kh", "1e5", "--lambda", "1e-6", "--json",
    ];
    let with = |extra: &[&str]| {
        let mut a = base.to_vec();
        a.extend_from_slice(extra);
        json(&a)
    };
    let per_axis = with(&["--dmp-scaling", "per-axis"]);
    // similarity is the default
    let similar = json(&base);
    // the demo's own endpoints: both reproduce the demo
    for v in [&per_axis, &similar] {
        assert!(v["costs"]["mse"].as_f64().unwrap() < 1e-3, "{v}");
    }
    let moved = ["--start", "-5,-12", "--end", "1,-1"];
    let (a, b) = (
        with(&[&moved[..], &["--dmp-scaling", "per-axis"]].concat()),
        with(&moved),
    );
    let (ma, mb) = (
        a["costs"]["mse"].as_f64().unwrap(),
        b["costs"]["mse"].as_f64().unwrap(),
    );
    assert!(
        (ma - mb).abs() > 1e-3 * ma,
        "per-axis {ma}, similarity {mb}"
    );
    let err = fail(&["adapt", "--dmp-scaling", "affine"]);
    assert!(
        err.contains("per-axis") && err.contains("similarity"),
        "{err}"
    );
}

#[test]
fn adapt_kmp_from_a_mat_file_with_via_points() {
    let dir = tempfile::tempdir().unwrap();
    succeed(&[
        "letters",
        "--letters",
        "G",
        "--format",
        "mat",
        "--out",
        dir.path().to_str().unwrap(),
    ]);
    let mat = dir.path().join("G.mat");
    let v = json(&[
        "adapt",
        "--model",
        "kmp",
        "--demos",
        mat.to_str().unwrap(),
        "--via",
        "0.25:-1,6",
        "--via",
        "1.2:8,-4",
        "--start",
        "8,10",
        "--end",
        "-3,1",
        "--json",
    ]);
    assert_eq!(v["model"], "kmp");
    assert_eq!(v["n_points"], 400);
    let via = v["constraint_errors"]["via"].as_array().unwrap();
    assert_eq!(via.len(), 2);
    assert!(via.iter().all(|e| e.as_f64().unwrap() < 0.1), "{via:?}");
    assert!(v["costs"]["mle"].as_f64().unwrap() > 0.0);
}

#[test]
fn bad_inputs_fail_with_a_clear_message() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "t,x,y\n0,1,oops\n").unwrap();
    let err = fail(&["adapt", "--demos", bad.to_str().unwrap()]);
    assert!(
        err.contains("bad.csv") && err.contains("line 2") && err.contains("`y`"),
        "{err}"
    );

    assert!(fail(&["adapt", "--model", "kmp", "--via", "3.5:0,0"]).contains("outside"));

    assert!(fail(&["adapt", "--start", "1,2,3"]).contains("dimension"));

    let csv = dir.path().join("never.csv");
    assert!(fail(&["adapt", "--kh", "-1", "--out", csv.to_str().unwrap()]).contains("k_h"));
    assert!(!csv.exists(), "no output file after a failure");

    // recipe files are checked before any triplet is generated, naming the file and field
    for (text, message) in [
        (
            "kmp_lost = 1.5",
            "kmp_lost must be a fraction in [0, 1], got 1.5",
        ),
        (
            "max_map_scale = 0.5",
            "max_map_scale must be a factor above 1",
        ),
        (
            "positive_pull = nan",
            "positive_pull must be a weight of 0 or more, got NaN",
        ),
        ("accelerations = 0.0", "positive weight"),
        ("kmp_los = 0.1", "unknown field"),
    ] {
        let recipe = dir.path().join("recipe.toml");
        std::fs::write(&recipe, text).unwrap();
        let weights = dir.path().join("never.safetensors");
        let err = fail(&[
            "train",
            "letters",
            "--recipe",
            recipe.to_str().unwrap(),
            "--out",
            weights.to_str().unwrap(),
        ]);
        assert!(
            err.contains(message) && err.contains("recipe.toml"),
            "{err}"
        );
        assert!(!weights.exists());
    }
    // every measured recipe in the research log is a valid recipe file
    let recipes = common::workspace().join("docs/research/recipes");
    for entry in std::fs::read_dir(&recipes).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let text = std::fs::read_to_string(&path).unwrap();
            // parsed by the same loader `train` uses; an epoch count of zero stops it right after
            let err = fail(&[
                "train",
                "letters",
                "--recipe",
                path.to_str().unwrap(),
                "--epochs",
                "0",
                "--out",
                dir.path().join("never.safetensors").to_str().unwrap(),
            ]);
            assert!(
                err.contains("--epochs"),
                "{}: {err}\n{text}",
                path.display()
            );
        }
    }
}

/// `sim peg` end to end: both metrics on both settings, JSON with the documented fields, and a
/// Rerun recording that holds the arm, block, paths, contacts and scalar series.
#[test]
fn sim_peg_json_and_rerun_recording() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("peg.rrd");
    let v = json(&[
        "sim",
        "peg",
        "--iters",
        "25",
        "--json",
        "--rerun",
        rrd.to_str().unwrap(),
        "--plot",
        dir.path().to_str().unwrap(),
    ]);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4, "two settings x two metrics");
    for run in runs {
        assert_fields(
            run,
            &[
                "setting",
                "metric",
                "success",
                "class",
                "insertion_depth",
                "lateral_error",
                "max_contact_force",
                "wall_seconds",
            ],
        );
        assert!(run["costs"]["learned"].is_f64() && run["costs"]["mse"].is_f64());
        let class = run["class"].as_str().unwrap();
        assert!(
            [
                "success",
                "rim_contact",
                "missed",
                "unreachable",
                "unstable"
            ]
            .contains(&class),
            "{class}"
        );
    }
    assert!(dir.path().join("peg-new_start-side.png").exists());
    assert!(rrd.exists() && !dir.path().join("peg.rrd.partial").exists());
    #[cfg(feature = "rerun")]
    {
        let entities = recorded_entities(&rrd);
        let base = "/world/runs/new_start/learned";
        // the layout it opens with: a tab per run, each a container of the scene beside a
        // column of two series and the outcome text
        let layout = blueprint_entities(&rrd);
        let count = |prefix: &str| {
            layout
                .iter()
                .filter(|e| e.starts_with(prefix) && !e.ends_with("/ViewContents"))
                .count()
        };
        // per run: the scene and the collision geometry (tabbed), two series, the outcome
        assert_eq!(count("/view/"), 4 * 5, "{layout:?}");
        assert_eq!(count("/container/"), 1 + 3 * 4, "{layout:?}");
        assert!(layout.contains("/viewport") && layout.contains("/time_panel"));
        for expected in [
            format!("{base}/outcome"),
            "/world/demo".to_string(),
            format!("{base}/arm/link4"),
            format!("{base}/arm/peg/visual/0"),
            format!("{base}/arm/peg/collision/boxes"),
            format!("{base}/arm/link3/visual/0"),
            format!("{base}/arm/link3/collision/capsules"),
            format!("{base}/block"),
            format!("{base}/adapted"),
            format!("{base}/desired"),
            format!("{base}/tip"),
            format!("{base}/contacts"),
            format!("{base}/insertion_depth"),
            format!("{base}/tuning/cost"),
            format!("{base}/task_frame"),
        ] {
            assert!(
                entities.contains(&expected),
                "{expected} not in {entities:?}"
            );
        }
    }
}

/// The tilted peg (issue's E5 pair for orientation): the learned metric inserts on both settings
/// along each hole's axis with the peg turned along it; the table says what MSE did; the
/// recording draws the hole's axis and the tool's.
#[test]
fn sim_peg_into_tilted_holes() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("tilted.rrd");
    let v = json(&[
        "sim",
        "peg",
        "--scenario",
        "scenarios/peg-tilted.toml",
        "--json",
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4);
    for run in runs {
        assert!(run["axis_error"].is_f64(), "{run}");
        if run["metric"] == "learned" {
            assert_eq!(run["class"], "success", "{run}");
            assert!(run["axis_error"].as_f64().unwrap() < 5.0);
        }
    }
    let table = String::from_utf8(
        common::succeed(&["sim", "peg", "--scenario", "scenarios/peg-tilted.toml"]).stdout,
    )
    .unwrap();
    assert!(table.contains("new_start_and_tilt   mse"), "{table}");
    #[cfg(feature = "rerun")]
    {
        let entities = recorded_entities(&rrd);
        let base = "/world/runs/new_start_and_tilt/learned";
        for expected in [format!("{base}/hole_axis"), format!("{base}/tool_axis")] {
            assert!(
                entities.contains(&expected),
                "{expected} not in {entities:?}"
            );
        }
    }
}

/// A hole beyond the arm's reach is refused before any run, naming the setting's field; the
/// scenario's own setting is attainable and the rates say so over all and over attainable
/// settings.
#[test]
fn sim_peg_refuses_a_hole_out_of_reach_and_reports_the_ceiling() {
    let dir = tempfile::tempdir().unwrap();
    let text = common::scenario_text("peg.toml");
    let (head, _) = text.split_once("[[settings]]").unwrap();
    let near = "[[settings]]\nname = \"near\"\nstart = [0.30, 0.25, 0.35]\n";
    for (name, extra, field) in [
        ("far.toml", "hole = [1.60, 0.0]", "settings[1].hole"),
        ("base.toml", "hole = [0.05, 0.0]", "settings[1].hole"),
        ("start.toml", "start = [0.0, 0.0, 1.5]", "settings[1].start"),
    ] {
        let scenario = dir.path().join(name);
        let second = if extra.starts_with("start") {
            format!("[[settings]]\nname = \"bad\"\n{extra}\n")
        } else {
            format!("[[settings]]\nname = \"bad\"\nstart = [0.60, 0.30, 0.32]\n{extra}\n")
        };
        std::fs::write(&scenario, format!("{head}{near}\n{second}")).unwrap();
        let err = fail(&["sim", "peg", "--scenario", scenario.to_str().unwrap()]);
        assert!(err.contains(name) && err.contains(field), "{err}");
    }
    let scenario = dir.path().join("reach.toml");
    std::fs::write(&scenario, format!("{head}{near}")).unwrap();
    let v = json(&[
        "sim",
        "peg",
        "--scenario",
        scenario.to_str().unwrap(),
        "--metric",
        "learned",
        "--iters",
        "12",
        "--json",
    ]);
    let references = v["references"].as_array().unwrap();
    assert_eq!(references.len(), 1);
    assert_eq!(references[0]["setting"], "near");
    assert_eq!(references[0]["attainable"], true, "{v}");
    assert_eq!(references[0]["grid_size"], 25);
    assert_eq!(v["attainable"]["settings"], 1);
    assert_eq!(v["attainable"]["attainable"], 1);
    let rates = &v["rates"]["learned"];
    assert_eq!(rates["runs"], 1);
    assert_eq!(rates["attainable_runs"], 1);
}

/// `sim peg` on an arm whose links are STL, OBJ and COLLADA meshes found through `package://`
/// and `--package-path` (the repository's arm with each capsule replaced by an enclosing
/// prism): without the package path the error names the package, with it both settings run and
/// the recording draws every meshed link as a mesh.
#[test]
fn sim_peg_on_a_meshed_arm_records_its_meshes() {
    let dir = tempfile::tempdir().unwrap();
    let shipped_urdf =
        std::fs::read_to_string(common::workspace().join("assets/robots/panda7/panda7.urdf"))
            .unwrap();
    let (urdf_text, _) = sim::mesh::capsules_to_meshes(
        &shipped_urdf,
        &dir.path().join("packages/panda_meshes/meshes"),
        |file| format!("package://panda_meshes/meshes/{file}"),
    )
    .unwrap();
    // the URDF outside its package, which is neither its ancestor nor beside one: its meshes
    // are found through `--package-path`
    let urdf = dir.path().join("robots/panda7.urdf");
    std::fs::create_dir_all(urdf.parent().unwrap()).unwrap();
    std::fs::write(&urdf, urdf_text).unwrap();
    let scenario = dir.path().join("peg.toml");
    let text = common::scenario_text("peg.toml");
    let shipped = common::workspace().join("assets/robots/panda7/panda7.urdf");
    std::fs::write(
        &scenario,
        text.replace(&format!("urdf = {shipped:?}"), &format!("urdf = {urdf:?}")),
    )
    .unwrap();
    let err = fail(&["sim", "peg", "--scenario", scenario.to_str().unwrap()]);
    assert!(
        err.contains("panda7.urdf")
            && err.contains("panda_meshes")
            && err.contains("--package-path"),
        "{err}"
    );
    let rrd = dir.path().join("meshed.rrd");
    let v = json(&[
        "sim",
        "peg",
        "--scenario",
        scenario.to_str().unwrap(),
        "--package-path",
        dir.path().join("packages").to_str().unwrap(),
        "--metric",
        "learned",
        "--iters",
        "12",
        "--json",
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "{v}");
    assert!(runs.iter().all(|r| r["class"].is_string()), "{v}");
    // the same folder named by the scenario itself, relative to the scenario file
    let with_packages = dir.path().join("peg-packages.toml");
    let text = std::fs::read_to_string(&scenario).unwrap();
    let (head, tail) = text.split_once("\n[demo]").unwrap();
    std::fs::write(
        &with_packages,
        format!("{head}\npackage_paths = [\"packages\"]\n\n[demo]{tail}"),
    )
    .unwrap();
    let again = json(&[
        "sim",
        "peg",
        "--scenario",
        with_packages.to_str().unwrap(),
        "--metric",
        "learned",
        "--iters",
        "12",
        "--json",
    ]);
    // the same runs, wall times aside
    let outcomes = |runs: &serde_json::Value| -> Vec<(String, String)> {
        runs.as_array()
            .unwrap()
            .iter()
            .map(|r| (r["class"].to_string(), r["insertion_depth"].to_string()))
            .collect()
    };
    assert_eq!(outcomes(&again["runs"]), outcomes(&v["runs"]));
    #[cfg(feature = "rerun")]
    {
        let entities = recorded_entities(&rrd);
        let base = "/world/runs/new_start/learned";
        for link in ["link2", "link3", "link4"] {
            for drawn in ["visual/0", "collision/mesh"] {
                assert!(
                    entities.contains(&format!("{base}/arm/{link}/{drawn}")),
                    "{link}/{drawn}: {entities:?}"
                );
            }
            assert!(!entities.contains(&format!("{base}/arm/{link}/collision/capsules")));
        }
    }
}

/// `sim push` end to end: both metrics on both settings, one JSON object with the outcome fields.
#[test]
fn sim_push_json() {
    let dir = tempfile::tempdir().unwrap();
    let rrd = dir.path().join("push.rrd");
    let v = json(&[
        "sim",
        "push",
        "--iters",
        "15",
        "--json",
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 4, "two settings x two metrics");
    for run in runs {
        assert_fields(
            run,
            &[
                "setting",
                "metric",
                "success",
                "class",
                "target_error",
                "tilt",
                "contact_steps",
            ],
        );
        let class = run["class"].as_str().unwrap();
        assert!(
            [
                "success",
                "lost_contact",
                "toppled",
                "missed",
                "unreachable",
                "unstable"
            ]
            .contains(&class),
            "{class}"
        );
        assert!(run["costs"]["mle"].is_f64());
    }
    #[cfg(feature = "rerun")]
    {
        let entities = recorded_entities(&rrd);
        let base = "/world/runs/new_points/learned";
        for expected in [
            "/world/demo".to_string(),
            format!("{base}/arm/link5"),
            format!("{base}/block"),
            format!("{base}/table"),
            format!("{base}/contacts"),
            format!("{base}/block_target_distance"),
            format!("{base}/adapted"),
            format!("{base}/tuning/cost"),
            format!("{base}/task_frame"),
        ] {
            assert!(
                entities.contains(&expected),
                "{expected} not in {entities:?}"
            );
        }
    }
}

/// `--setting` runs only the settings it names (and their references); a name the scenario
/// lacks is refused before any run, listing the ones it has.
#[test]
fn sim_runs_only_the_settings_asked_for() {
    let v = json(&[
        "sim",
        "push",
        "--setting",
        "far_points",
        "--metric",
        "learned",
        "--iters",
        "12",
        "--json",
    ]);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1, "{v}");
    assert_eq!(runs[0]["setting"], "far_points");
    assert_eq!(v["references"].as_array().unwrap().len(), 1);
    assert_eq!(v["attainable"]["settings"], 1);
    let err = fail(&["sim", "peg", "--setting", "new_start", "--setting", "nope"]);
    assert!(
        err.contains("--setting nope")
            && err.contains("peg.toml")
            && err.contains("new_start, new_start_and_hole"),
        "{err}"
    );
}

/// Every one of `fields` is present (not null) in `run`.
fn assert_fields(run: &serde_json::Value, fields: &[&str]) {
    for field in fields {
        assert!(!run[field].is_null(), "{field} missing in {run}");
    }
}

/// Entity paths in a Rerun recording.
#[cfg(feature = "rerun")]
fn recorded_entities(rrd: &std::path::Path) -> std::collections::BTreeSet<String> {
    decoded_entities(rrd, false)
}

/// The entity paths of the blueprint the recording carries (containers, views, panels).
#[cfg(feature = "rerun")]
fn blueprint_entities(rrd: &std::path::Path) -> std::collections::BTreeSet<String> {
    decoded_entities(rrd, true)
}

/// For each entity of a Rerun recording, each component it holds with its number of values.
#[cfg(feature = "rerun")]
fn recorded_components(
    rrd: &std::path::Path,
) -> std::collections::BTreeMap<String, std::collections::BTreeMap<String, usize>> {
    let mut components = std::collections::BTreeMap::<_, std::collections::BTreeMap<_, _>>::new();
    for chunk in decoded_chunks(rrd) {
        let entity = components
            .entry(chunk.entity_path().to_string())
            .or_default();
        for descriptor in chunk.component_descriptors() {
            if let Some(values) = chunk.raw_component_array(descriptor.component) {
                entity.insert(descriptor.component.to_string(), values.len());
            }
        }
    }
    components
}

/// The packed RGBA (0xRRGGBBAA) of the Mesh3D at `entity`.
#[cfg(feature = "rerun")]
fn albedo(rrd: &std::path::Path, entity: &str) -> Option<u32> {
    use rerun::external::arrow::array::{Array, UInt32Array};
    decoded_chunks(rrd)
        .into_iter()
        .filter(|c| c.entity_path().to_string() == entity)
        .find_map(|chunk| {
            let values = chunk.raw_component_array("Mesh3D:albedo_factor".into())?;
            let colors = values.as_any().downcast_ref::<UInt32Array>()?;
            (!colors.is_empty()).then(|| colors.value(0))
        })
}

/// The recording's data chunks (the blueprint's aside).
#[cfg(feature = "rerun")]
fn decoded_chunks(rrd: &std::path::Path) -> Vec<rerun::log::Chunk> {
    use rerun::external::re_log_encoding::DecoderApp;
    let file = std::io::BufReader::new(std::fs::File::open(rrd).unwrap());
    DecoderApp::decode_eager(file)
        .unwrap()
        .filter_map(|message| match message.unwrap() {
            rerun::log::LogMsg::ArrowMsg(store, arrow) if !store.is_blueprint() => {
                Some(rerun::log::Chunk::from_arrow_msg(&arrow).unwrap())
            }
            _ => None,
        })
        .collect()
}

#[cfg(feature = "rerun")]
fn decoded_entities(rrd: &std::path::Path, blueprint: bool) -> std::collections::BTreeSet<String> {
    use rerun::external::re_log_encoding::DecoderApp;
    let file = std::io::BufReader::new(std::fs::File::open(rrd).unwrap());
    let mut entities = std::collections::BTreeSet::new();
    for message in DecoderApp::decode_eager(file).unwrap() {
        if let rerun::log::LogMsg::ArrowMsg(store, arrow) = message.unwrap()
            && store.is_blueprint() == blueprint
        {
            let chunk = rerun::log::Chunk::from_arrow_msg(&arrow).unwrap();
            entities.insert(chunk.entity_path().to_string());
        }
    }
    entities
}

/// `tune --optimizer gd-ls`: the line-search descent runs from the default Theta, says which
/// optimizer it was and never ends above where it started.
#[test]
fn tune_with_line_search_json() {
    let v = json(&[
        "tune",
        "--model",
        "dmp",
        "--letter",
        "A",
        "--start=-5,-12",
        "--end=1,-1",
        "--optimizer",
        "gd-ls",
        "--iters",
        "10",
        "--json",
    ]);
    assert_eq!(v["optimizer"], "gd-ls");
    let (initial, best) = (
        v["initial_cost"].as_f64().unwrap(),
        v["best_cost"].as_f64().unwrap(),
    );
    assert!(best < initial, "{initial} -> {best}");
    assert!(v["history"].as_array().unwrap().len() >= 11);
}

/// A 3-D CSV of two demonstrations (a rising arc, sampled unevenly), as a recorded robot
/// path would come.
fn write_3d_demos(path: &std::path::Path) {
    let mut text = String::from("t,demo,x,y,z\n");
    for demo in 0..2 {
        let n = 300 + 40 * demo;
        for i in 0..n {
            let u = i as f64 / (n - 1) as f64;
            let t = 2.5 * (u + 0.02 * (7.0 * u).sin() * u * (1.0 - u));
            let w = 1.0 + 0.05 * demo as f64;
            let x = 0.3 * w * (std::f64::consts::PI * u).sin() + 0.2 * u;
            let y = 0.15 * (2.0 * std::f64::consts::PI * u).sin() + 0.4 * u;
            let z = 0.1 + 0.05 * u * u;
            text.push_str(&format!("{t},{demo},{x},{y},{z}\n"));
        }
    }
    std::fs::write(path, text).unwrap();
}

/// 3-D demonstrations are scored by the shipped 2-D letter weights over the coordinate planes:
/// `adapt` reports `costs.learned` and draws the three coordinate views, `tune` lowers it; a 1-D
/// demo is refused with the choices.
#[test]
fn three_d_demos_get_the_learned_metric() {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("arc3d.csv");
    write_3d_demos(&csv);
    let points = ["--start=0.01,0.02,0.09", "--end=0.25,0.38,0.16"];
    let png = dir.path().join("arc.png");
    let adapted = json(
        &[
            &["adapt", "--model", "dmp", "--demos", csv.to_str().unwrap()][..],
            &points,
            &["--json", "--plot", png.to_str().unwrap()],
        ]
        .concat(),
    );
    for view in ["arc.png", "arc-xz.png", "arc-yz.png"] {
        let len = std::fs::metadata(dir.path().join(view)).map_or(0, |m| m.len());
        assert!(len > 1000, "{view}: {len} bytes");
    }
    assert_eq!(adapted["dim"], 3);
    let learned = adapted["costs"]["learned"].as_f64().expect("costs.learned");
    assert!(learned > 0.0);
    let tuned = json(
        &[
            &["tune", "--model", "dmp", "--demos", csv.to_str().unwrap()][..],
            &points,
            &["--optimizer", "gd", "--iters", "8", "--json"],
        ]
        .concat(),
    );
    let (initial, best) = (
        tuned["initial_cost"].as_f64().unwrap(),
        tuned["best_cost"].as_f64().unwrap(),
    );
    assert!(
        (initial - learned).abs() < 1e-6 * learned,
        "{initial} vs {learned}"
    );
    assert!(best < initial, "{initial} -> {best}");
    assert!((tuned["costs"]["learned"].as_f64().unwrap() - best).abs() < 1e-6 * best);

    let line = dir.path().join("line1d.csv");
    let text: String = std::iter::once("t,x\n".to_string())
        .chain((0..100).map(|i| format!("{},{}\n", i as f64 * 0.01, (i as f64 * 0.05).sin())))
        .collect();
    std::fs::write(&line, text).unwrap();
    let err = fail(&[
        "tune",
        "--model",
        "dmp",
        "--demos",
        line.to_str().unwrap(),
        "--end=2",
        "--iters",
        "2",
    ]);
    assert!(
        err.contains("2-D and 3-D") && err.contains("--metric"),
        "{err}"
    );
}

/// `experiments metric --letters A,NAME=FILE` runs E1's KMP sweep on demonstrations from a file
/// (here the project's G written to CSV, as a user's recorded set would be); bad entries name
/// what is wrong.
#[test]
fn experiments_run_on_demonstrations_from_a_file() {
    let dir = tempfile::tempdir().unwrap();
    let letters = dir.path().join("letters");
    succeed(&[
        "letters",
        "--letters",
        "G",
        "--format",
        "csv",
        "--seed",
        "3",
        "--out",
        letters.to_str().unwrap(),
    ]);
    let file = letters.join("G.csv");
    let report = dir.path().join("e1");
    let entry = format!("A,mine={}", file.display());
    succeed(&[
        "experiments",
        "metric",
        "--seeds",
        "1",
        "--letters",
        &entry,
        "--out",
        report.to_str().unwrap(),
    ]);
    let e1: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("e1-metric.json")).unwrap()).unwrap();
    let cases: Vec<&str> = e1["cases"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| c["case"].as_str().unwrap())
        .collect();
    assert_eq!(cases, ["A-dmp-seed0", "mine-kmp-seed0"]);
    let md = std::fs::read_to_string(report.join("e1-metric.md")).unwrap();
    assert!(md.contains("| mine-kmp | near | learned |"), "{md}");

    for (letters, expected) in [
        ("A", "two entries"),
        ("A,mine=/nonexistent/G.csv", "/nonexistent/G.csv"),
        ("A,bad name=x.csv", "letters, digits or `_`"),
        ("A,GG", "one letter"),
        ("A,mine=", "a demonstration file after `=`"),
    ] {
        let err = fail(&[
            "experiments",
            "metric",
            "--seeds",
            "1",
            "--letters",
            letters,
        ]);
        assert!(err.contains(expected), "{letters}: {err}");
    }
}

/// `experiments metric --human DIR` cross-validates on recorded letters: one encoder per fold,
/// trained without the fold's letters (its metadata says so and names the data), every letter
/// scored with DMP and KMP; a second run reuses the fold weights; bad folds and folders are
/// refused naming the flag.
#[test]
fn experiments_cross_validate_on_recorded_letters() {
    let dir = tempfile::tempdir().unwrap();
    let recorded = dir.path().join("recorded");
    succeed(&[
        "letters",
        "--letters",
        "B,C,D,E,J,L",
        "--format",
        "csv",
        "--seed",
        "5",
        "--out",
        recorded.to_str().unwrap(),
    ]);
    let out = dir.path().join("cv");
    let run = || {
        xtask(&[
            "experiments",
            "metric",
            "--human",
            recorded.to_str().unwrap(),
            "--folds",
            "2",
            "--seeds",
            "1",
            "--triplets",
            "300",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let stderr = |out: std::process::Output| String::from_utf8_lossy(&out.stderr).into_owned();
    let first = stderr(assert_succeeded(run()));
    assert!(first.contains("training on"), "{first}");
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("human-cv.json")).unwrap()).unwrap();
    assert_eq!(report["folds"], serde_json::json!(["BDJ", "CEL"]));
    let letters = report["runs"][0]["letters"].as_array().unwrap();
    assert_eq!(letters.len(), 12, "six letters, DMP and KMP each");
    let criteria = report["runs"][0]["criteria"].as_array().unwrap();
    let primitives: Vec<&str> = criteria
        .iter()
        .map(|c| c["primitive"].as_str().unwrap())
        .collect();
    assert_eq!(primitives, ["dmp", "kmp"]);
    for c in criteria {
        assert!(c["mean_spearman"]["learned"].is_number(), "{c}");
    }
    // fold 0 scores B, D, J: its encoder never saw them
    let meta: serde_json::Value = serde_json::from_slice(
        &std::fs::read(out.join("folds/fold0-of2-seed0-BDJ.safetensors.json")).unwrap(),
    )
    .unwrap();
    let trained = format!(
        "{}{}",
        meta["train_letters"].as_str().unwrap(),
        meta["heldout_letters"].as_str().unwrap()
    );
    assert!(!trained.contains(['B', 'D', 'J']), "{trained}");
    assert_eq!(meta["demos"], recorded.to_str().unwrap());
    let md = std::fs::read_to_string(out.join("human-cv.md")).unwrap();
    assert!(md.contains("| 0 | near | kmp | 6 |"), "{md}");

    let second = stderr(assert_succeeded(run()));
    assert!(
        !second.contains("training on"),
        "fold weights are reused: {second}"
    );

    for (extra, expected) in [
        (&["--folds", "1"][..], "--folds"),
        (&["--folds", "7"][..], "--folds"),
    ] {
        let args = [
            &[
                "experiments",
                "metric",
                "--human",
                recorded.to_str().unwrap(),
            ][..],
            extra,
        ]
        .concat();
        let err = fail(&args);
        assert!(err.contains(expected), "{extra:?}: {err}");
    }
    let err = fail(&["experiments", "metric", "--human", "/nonexistent/letters"]);
    assert!(err.contains("--human /nonexistent/letters"), "{err}");
}

/// `train letters --demos DIR` trains on recorded letter files: the project's own letters
/// written to CSV give the built-in triplets exactly (same data hash and accuracy); a folder
/// without the held-out letters is refused naming them.
#[test]
fn train_letters_on_recorded_files() {
    let dir = tempfile::tempdir().unwrap();
    let recorded = dir.path().join("recorded");
    succeed(&[
        "letters",
        "--seed",
        "1000",
        "--format",
        "csv",
        "--out",
        recorded.to_str().unwrap(),
    ]);
    let train = |extra: &[&str], weights: &std::path::Path| {
        let args = [
            &[
                "train",
                "letters",
                "--triplets",
                "300",
                "--epochs",
                "1",
                "--out",
            ][..],
            &[weights.to_str().unwrap()],
            extra,
        ]
        .concat();
        xtask(&args)
    };
    let meta = |weights: &std::path::Path| -> serde_json::Value {
        let path = weights.with_extension("safetensors.json");
        serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
    };
    let builtin = dir.path().join("builtin.safetensors");
    let from_files = dir.path().join("files.safetensors");
    for (extra, weights) in [
        (&[][..], &builtin),
        (&["--demos", recorded.to_str().unwrap()][..], &from_files),
    ] {
        assert_succeeded(train(extra, weights));
    }
    let (a, b) = (meta(&builtin), meta(&from_files));
    assert_eq!(a["data_hash"], b["data_hash"]);
    assert_eq!(a["validation_accuracy"], b["validation_accuracy"]);
    assert_eq!(b["demos"], recorded.to_str().unwrap());
    assert!(a.get("demos").is_none());

    std::fs::remove_file(recorded.join("G.csv")).unwrap();
    let err = assert_failed(train(
        &["--demos", recorded.to_str().unwrap()],
        &dir.path().join("never.safetensors"),
    ));
    assert!(err.contains("held-out letter(s) G"), "{err}");
    assert!(!dir.path().join("never.safetensors").exists());
}

/// A recipe with `accelerations` writes weights that declare their third set of channels, and
/// `adapt` and `tune` score with them.
#[test]
fn train_letters_with_accelerations_and_score_with_them() {
    let dir = tempfile::tempdir().unwrap();
    let weights = dir.path().join("acc.safetensors");
    let w = weights.to_str().unwrap();
    let recipe = dir.path().join("acc.toml");
    std::fs::write(&recipe, "accelerations = 0.003\n").unwrap();
    succeed(&[
        "train",
        "letters",
        "--triplets",
        "300",
        "--epochs",
        "1",
        "--recipe",
        recipe.to_str().unwrap(),
        "--out",
        w,
    ]);
    let meta: serde_json::Value =
        serde_json::from_slice(&std::fs::read(weights.with_extension("safetensors.json")).unwrap())
            .unwrap();
    assert_eq!(meta["config"]["accelerations"], true);
    assert!(
        meta["normalisation"]["acceleration_weight"]
            .as_f64()
            .unwrap()
            > 0.0
    );
    let adapt = |weights: Option<&str>| {
        let mut args = vec![
            "adapt", "--model", "dmp", "--letter", "A", "--start", "-5,-12", "--end", "1,-1",
            "--json",
        ];
        args.extend(weights.map(|w| ["--weights", w]).into_iter().flatten());
        json(&args)["costs"]["learned"].as_f64().unwrap()
    };
    let (with, shipped) = (adapt(Some(w)), adapt(None));
    assert!(
        with.is_finite() && with > 0.0 && with != shipped,
        "{with} vs {shipped}"
    );
    let tuned = json(&[
        "tune",
        "--model",
        "dmp",
        "--letter",
        "A",
        "--start",
        "-5,-12",
        "--end",
        "1,-1",
        "--optimizer",
        "gd",
        "--iters",
        "3",
        "--weights",
        w,
        "--json",
    ]);
    assert!(tuned["best_cost"].as_f64().unwrap() <= tuned["initial_cost"].as_f64().unwrap());
}

/// `letters` refuses counts that would write a file `adapt` rejects, and writes nothing.
#[test]
fn letters_refuses_an_empty_or_huge_count() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("letters");
    for count in ["0", "1000000000"] {
        let err = fail(&[
            "letters",
            "--letters",
            "A",
            "--count",
            count,
            "--out",
            out.to_str().unwrap(),
        ]);
        assert!(err.contains("--count"), "{err}");
        assert!(!out.exists());
    }
    let err = fail(&["letters", "--letters", "12", "--out", out.to_str().unwrap()]);
    assert!(err.contains("names no letter"), "{err}");
}

/// `sim` takes the one `--metric` flag `tune` takes; a metric the task is not compared with
/// (MLE for the peg's DMP, MSE for pushing's KMP) is refused before any run, naming the flag.
#[test]
fn sim_refuses_the_other_primitives_metric_before_running() {
    let err = fail(&["sim", "peg", "--metric", "mle", "--json"]);
    assert!(
        err.contains("--metric mle") && err.contains("DMP") && err.contains("mse"),
        "{err}"
    );
    let err = fail(&["sim", "push", "--metric", "mse", "--json"]);
    assert!(
        err.contains("--metric mse") && err.contains("KMP") && err.contains("mle"),
        "{err}"
    );
}

/// A 6-joint arm of the user's own — OBJ, STL and COLLADA meshes found through `package://`,
/// a two-finger gripper whose second finger mimics the first, no tool of ours — runs `sim peg`
/// with the `[tool]` table attaching the peg and `home = "ik"`; the recording draws the arm
/// from its visuals (finer meshes than the collision ones, a named material, a sphere), its
/// collision shapes apart, and the attached peg on its link.
#[test]
fn sim_peg_on_a_user_arm_with_a_gripper_and_a_tool_table() {
    use sim::mesh::{MeshFormat, TriangleMesh};
    let dir = tempfile::tempdir().unwrap();
    let package = dir.path().join("my_arm_description");
    std::fs::create_dir_all(package.join("meshes")).unwrap();
    std::fs::create_dir_all(package.join("urdf")).unwrap();
    // (joint height above the previous joint, axis, effort, mass, body length, radius)
    let links = [
        (0.0, "0 0 1", 150.0, 4.0, 0.25, 0.07),
        (0.25, "0 1 0", 150.0, 4.0, 0.40, 0.065),
        (0.40, "0 1 0", 80.0, 3.0, 0.20, 0.06),
        (0.20, "0 0 1", 30.0, 1.5, 0.20, 0.05),
        (0.20, "0 1 0", 30.0, 1.2, 0.08, 0.05),
        (0.08, "0 0 1", 20.0, 0.5, 0.05, 0.04),
    ];
    let formats = [MeshFormat::Obj, MeshFormat::Stl, MeshFormat::Collada];
    let mut urdf = String::from("<robot name=\"my_arm\">\n");
    // collision meshes of 12 sides, visual meshes of 24 (as a CAD export's finer visuals)
    const VISUAL_SIDES: usize = 24;
    let link = |name: &str, mass: f64, length: f64, radius: f64, k: usize| {
        let format = formats[k % 3];
        let geometry = |role: &str, sides: usize| {
            let file = format!("{name}_{role}.{}", format.extension());
            TriangleMesh::frustum(radius, radius, 0.0, length, sides)
                .write(&package.join("meshes").join(&file), format)
                .unwrap();
            format!(
                "<geometry><mesh filename=\"package://my_arm_description/meshes/{file}\"/></geometry>"
            )
        };
        format!(
            "<link name=\"{name}\"><inertial><origin xyz=\"0 0 {}\"/><mass value=\"{mass}\"/>\
             <inertia ixx=\"0.02\" ixy=\"0\" ixz=\"0\" iyy=\"0.02\" iyz=\"0\" izz=\"0.01\"/>\
             </inertial><visual>{}<material name=\"anodised\"/></visual>\
             <collision>{}</collision></link>\n",
            0.5 * length,
            geometry("visual", VISUAL_SIDES),
            geometry("collision", 12),
        )
    };
    urdf += "<material name=\"anodised\"><color rgba=\"0.2 0.3 0.8 1\"/></material>\n";
    urdf += &link("base", 3.0, 0.1, 0.09, 0);
    for (k, (height, axis, effort, mass, length, radius)) in links.iter().enumerate() {
        let (parent, child) = (
            if k == 0 {
                "base".to_string()
            } else {
                format!("link{k}")
            },
            format!("link{}", k + 1),
        );
        urdf += &link(&child, *mass, *length, *radius, k + 1);
        let height = if k == 0 { 0.1 } else { *height };
        urdf += &format!(
            "<joint name=\"joint{}\" type=\"revolute\"><parent link=\"{parent}\"/>\
             <child link=\"{child}\"/><origin xyz=\"0 0 {height}\"/><axis xyz=\"{axis}\"/>\
             <limit lower=\"-2.9\" upper=\"2.9\" velocity=\"2.0\" effort=\"{effort}\"/></joint>\n",
            k + 1
        );
    }
    // the flange frame, a gripper on it, two fingers (the second mimics the first)
    urdf += "<link name=\"tool0\"/>\n<joint name=\"flange\" type=\"fixed\"><parent link=\"link6\"/>\
             <child link=\"tool0\"/><origin xyz=\"0 0 0.05\"/></joint>\n";
    // the gripper also shows a sphere of its own on top
    urdf += &link("gripper", 0.4, 0.04, 0.045, 0).replace(
        "<collision>",
        "<visual><origin xyz=\"0 0 0.04\"/><geometry><sphere radius=\"0.01\"/></geometry></visual>\
         <collision>",
    );
    urdf += "<joint name=\"gripper_mount\" type=\"fixed\"><parent link=\"tool0\"/>\
             <child link=\"gripper\"/></joint>\n";
    for (finger, side) in [("finger_left", 1.0), ("finger_right", -1.0)] {
        urdf += &link(finger, 0.05, 0.05, 0.008, 1);
        let mimic = if side < 0.0 {
            "<mimic joint=\"finger_left_joint\" multiplier=\"1\"/>"
        } else {
            ""
        };
        urdf += &format!(
            "<joint name=\"{finger}_joint\" type=\"prismatic\"><parent link=\"gripper\"/>\
             <child link=\"{finger}\"/><origin xyz=\"0 {} 0.04\"/><axis xyz=\"0 {side} 0\"/>\
             <limit lower=\"0\" upper=\"0.03\" velocity=\"0.1\" effort=\"20\"/>{mimic}</joint>\n",
            0.02 * side
        );
    }
    urdf += "</robot>\n";
    let urdf_path = package.join("urdf/my_arm.urdf");
    std::fs::write(&urdf_path, urdf).unwrap();
    let text = common::scenario_text("peg.toml");
    let (head, rest) = text.split_once("[robot]").unwrap();
    let (_, tail) = rest.split_once("\n[demo]").unwrap();
    let scenario = dir.path().join("peg-my-arm.toml");
    std::fs::write(
        &scenario,
        format!(
            "{head}[robot]\nurdf = {urdf_path:?}\nend_effector = \"tool0\"\nhome = \"ik\"\n\n\
             [tool]\nshape = \"square\"\nwidth = 0.02\nlength = 0.12\nmass = 0.3\n\
             offset = [0.0, 0.0, 0.09]\n\n[demo]{tail}"
        ),
    )
    .unwrap();
    let rrd = dir.path().join("my-arm.rrd");
    let v = json(&[
        "sim",
        "peg",
        "--scenario",
        scenario.to_str().unwrap(),
        "--metric",
        "mse",
        "--iters",
        "12",
        "--json",
        "--rerun",
        rrd.to_str().unwrap(),
    ]);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "{v}");
    for run in runs {
        let class = run["class"].as_str().unwrap();
        assert!(
            ["success", "rim_contact", "missed"].contains(&class),
            "the arm ran the setting: {run}"
        );
    }
    #[cfg(feature = "rerun")]
    {
        let entities = recorded_entities(&rrd);
        let base = "/world/runs/new_start/mse";
        assert!(
            entities.contains(&format!("{base}/arm/link6/tool/boxes")),
            "{entities:?}"
        );
        let components = recorded_components(&rrd);
        let held = |entity: &str, component: &str| {
            components
                .get(&format!("{base}/arm/{entity}"))
                .and_then(|c| c.get(component))
                .copied()
        };
        // a frustum of n sides: n quads and two n-gon fans
        let triangles = |sides: usize| 4 * sides;
        for link in ["base", "link3", "link4", "link5", "finger_right"] {
            assert_eq!(
                held(&format!("{link}/visual/0"), "Mesh3D:triangle_indices"),
                Some(triangles(VISUAL_SIDES)),
                "{link}: {:?}",
                components.get(&format!("{base}/arm/{link}/visual/0"))
            );
            let vertices = held(&format!("{link}/visual/0"), "Mesh3D:vertex_positions");
            assert!(vertices.is_some());
            assert_eq!(
                held(&format!("{link}/visual/0"), "Mesh3D:vertex_normals"),
                vertices
            );
            assert!(held(&format!("{link}/collision/mesh"), "Mesh3D:triangle_indices").is_some());
        }
        assert_eq!(
            held("gripper/visual/1", "Ellipsoids3D:half_sizes"),
            Some(1),
            "{:?}",
            components.get(&format!("{base}/arm/gripper/visual/1"))
        );
        assert_eq!(
            albedo(&rrd, &format!("{base}/arm/link3/visual/0")),
            Some(0x334dccff),
            "the material the visual names"
        );
    }
}

/// `adapt` and `tune` with limits: the adaptation keeps them on the dense grid where the
/// unlimited one breaks them, the report says both and the shape change, the CSV and the
/// figure are written, and malformed or contradictory limits are refused naming the flag.
#[test]
fn adapt_and_tune_keep_limits() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, png) = (dir.path().join("k.csv"), dir.path().join("k.png"));
    let v = json(&[
        "adapt",
        "--model",
        "kmp",
        "--letter",
        "G",
        "--bounds",
        "x<=6@0.3:1.7",
        "--halfspace",
        "0,1>=-4",
        "--json",
        "--out",
        csv.to_str().unwrap(),
        "--plot",
        png.to_str().unwrap(),
    ]);
    let limits = &v["limits"];
    let before = limits["unconstrained_violation"]["position"]
        .as_f64()
        .unwrap();
    let after = limits["max_violation"]["position"].as_f64().unwrap();
    assert!(before > 0.5, "the unlimited G should cross x = 6: {limits}");
    assert!(after < 1e-6, "{limits}");
    assert!(limits["shape_change"]["rms"].as_f64().unwrap() > 0.0);
    let text = std::fs::read_to_string(&csv).unwrap();
    let xs: Vec<(f64, f64)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<f64> = l.split(',').map(|v| v.parse().unwrap()).collect();
            (f[0], f[1])
        })
        .collect();
    assert!(
        xs.iter()
            .all(|&(t, x)| !(0.3..=1.7).contains(&t) || x <= 6.0 + 1e-6)
    );
    assert!(std::fs::metadata(&png).unwrap().len() > 1000);

    let v = json(&[
        "tune",
        "--model",
        "dmp",
        "--letter",
        "A",
        "--start=-5,-12",
        "--end=1,-1",
        "--velocity-bounds",
        "y<=40",
        "--iters",
        "12",
        "--json",
    ]);
    // the bar at the solver's rows: 1e-6 of the letter's size (about 17) per second of
    // its duration (2 s)
    let speed = v["limits"]["max_violation"]["velocity"].as_f64().unwrap();
    assert!(speed < 1e-6 * 17.0 / 2.0, "{}", v["limits"]);
    assert_eq!(v["judge"]["limit_violations"], 0);

    for (flag, value, says) in [
        ("--bounds", "q>=1", "--bounds"),
        ("--bounds", "x>=10,x<=4", "cannot both hold"),
        ("--halfspace", "1>=2", "coefficients"),
        ("--bounds", "x>=1@2:1", "window"),
        ("--plane", "1,0=1e400", "finite"),
    ] {
        let err = fail(&["adapt", "--model", "kmp", "--letter", "G", flag, value]);
        assert!(err.contains(says), "{flag} {value}: {err}");
    }
}
