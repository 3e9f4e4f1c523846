//! Rerun recordings of simulated runs (`--rerun FILE.rrd`), behind the `rerun` feature.
//!
//! Entity layout, per run under `world/runs/<setting>/<metric>/`: `arm/<link>` (a per-step
//! transform) holding `visual/<k>` (the URDF's visuals: meshes as `Mesh3D`, primitives as boxes,
//! cylinders, capsules and spheres), `collision` (the shapes rapier collides) and `tool` (a tool
//! the scenario attached); the blueprint's scene view shows the visuals, a tab beside it the
//! collision shapes. Then the task's fixed boxes (`table`, `block` …), its moving objects
//! (e.g. the pushed `block`, a box per step), fixed arrows (`hole_axis`) and arrows per step
//! (`tool_axis`), `adapted` (path), `desired` (labelled points),
//! `target` and `tip` (points per step), `contacts` (tool–object contact points per step), the
//! task's scalars per step on the `sim_time` timeline (`insertion_depth`,
//! `block_target_distance`) and `tuning/cost` (the tuned cost per evaluation, a static bar
//! chart); the demonstrations under `world/demo`. A regular file is written under a temporary
//! name and renamed when complete (`lfd_core::io::StagedOutput`).

use std::path::Path;

use crate::Result;
use crate::task::TaskView;
use harness::TaskRun;
use sim::controller::SceneFrame;

/// Records runs into one `.rrd` file, or does nothing when no file was asked for.
pub struct Recorder {
    #[cfg(feature = "rerun")]
    inner: Option<active::Active>,
}

impl Recorder {
    /// A recorder writing to `path`, or an inactive one.
    pub fn new(path: Option<&Path>) -> Result<Self> {
        #[cfg(feature = "rerun")]
        {
            Ok(Self {
                inner: path.map(active::Active::new).transpose()?,
            })
        }
        #[cfg(not(feature = "rerun"))]
        {
            if path.is_some() {
                return Err(crate::VizError::Recording(
                    "a recording needs the Rerun SDK: this build lacks the `rerun` feature (xtask \
                     turns it on by default)"
                        .into(),
                ));
            }
            Ok(Self {})
        }
    }

    /// Logs what all runs share (the demonstrations).
    pub fn static_scene(&mut self, _demos: &[lfd_core::Trajectory]) -> Result<()> {
        #[cfg(feature = "rerun")]
        if let Some(a) = &mut self.inner {
            a.static_scene(_demos)?;
        }
        Ok(())
    }

    /// Starts run `name` of `task`'s `setting`: logs the boxes and labelled desired points the
    /// task shows of it.
    pub fn begin_run<T: TaskView>(
        &mut self,
        _name: &str,
        _task: &T,
        _setting: &T::Setting,
    ) -> Result<()> {
        #[cfg(feature = "rerun")]
        if let Some(a) = &mut self.inner {
            let (boxes, desired, arrows) = _task.marks(_setting);
            a.begin_run(_name, &boxes, &desired, &arrows)?;
        }
        Ok(())
    }

    /// Logs one physics step of run `name` (poses every 10th step and whenever there is contact).
    pub fn frame(&mut self, _name: &str, _frame: &SceneFrame<'_>) {
        #[cfg(feature = "rerun")]
        if let Some(a) = &mut self.inner {
            a.frame(_name, _frame);
        }
    }

    /// Ends run `name`: logs its adapted path, the cost of each tuning evaluation and its
    /// outcome as a markdown text.
    pub fn end_run<O: sim::TaskOutcome>(&mut self, _name: &str, _run: &TaskRun<O>) -> Result<()> {
        #[cfg(feature = "rerun")]
        if let Some(a) = &mut self.inner {
            let costs: Vec<f64> = _run
                .tuning
                .as_ref()
                .map(|t| t.history.iter().map(|e| e.cost).collect())
                .unwrap_or_default();
            let text = crate::task::outcome_text(_name, _run);
            a.end_run(_name, Some(&_run.adapted), &costs, Some(&_run.frame), &text)?;
        }
        Ok(())
    }

    /// Flushes and moves the finished file into place.
    pub fn finish(self) -> Result<()> {
        #[cfg(feature = "rerun")]
        if let Some(a) = self.inner {
            a.finish()?;
        }
        Ok(())
    }
}

#[cfg(feature = "rerun")]
mod active {
    use std::path::Path;

    use crate::{Result, VizError};
    use rerun::blueprint::{
        BarChartView, Blueprint, BlueprintActivation, Horizontal, Spatial3DView, Tabs,
        TextDocumentView, TimePanel, TimeSeriesView, Vertical,
    };
    use rerun::{
        Arrows3D, BarChart, Boxes3D, Capsules3D, Color, Cylinders3D, Ellipsoids3D, LineStrips3D,
        Mesh3D, Points3D, RecordingStream, RecordingStreamBuilder, Scalars, TextDocument,
        Transform3D,
    };
    use sim::controller::SceneFrame;
    use sim::rapier3d::prelude::{ColliderHandle, Pose, Shape, ShapeType};

    use crate::task::{StaticArrows, StaticBoxes};

    const DEMO: [u8; 3] = [150, 150, 150];
    const ADAPTED: [u8; 3] = [214, 39, 40];
    const ARM: [u8; 3] = [230, 230, 235];
    const TOOL: [u8; 3] = [255, 170, 40];
    const BLOCK: [u8; 3] = [90, 120, 200];

    /// Appends the triangles of a mesh-like `shape` placed at `pose` in its link (a convex
    /// hull, a triangle mesh, or a compound of them, as URDF meshes load) to `mesh`.
    fn triangles_of(shape: &dyn Shape, pose: &Pose, mesh: &mut (Vec<[f32; 3]>, Vec<[u32; 3]>)) {
        let (vertices, triangles) = if let Some(hull) = shape.as_convex_polyhedron() {
            hull.to_trimesh()
        } else if let Some(trimesh) = shape.as_trimesh() {
            (trimesh.vertices().to_vec(), trimesh.indices().to_vec())
        } else if let Some(compound) = shape.as_compound() {
            for (part_pose, part) in compound.shapes() {
                triangles_of(part.as_ref(), &(*pose * *part_pose), mesh);
            }
            return;
        } else {
            return;
        };
        let offset = mesh.0.len() as u32;
        mesh.0.extend(vertices.into_iter().map(|v| {
            let w = pose.transform_point(v);
            [w.x, w.y, w.z]
        }));
        mesh.1
            .extend(triangles.into_iter().map(|t| t.map(|i| i + offset)));
    }

    fn rgb(c: [u8; 3]) -> Color {
        Color::from_rgb(c[0], c[1], c[2])
    }

    pub struct Active {
        stream: RecordingStream,
        output: lfd_core::io::StagedOutput,
        step: usize,
        error: Option<VizError>,
        /// The runs begun, in order: one blueprint tab each.
        runs: Vec<Run>,
    }

    /// A run of the recording: its name (`setting/metric`) and the links drawn for it (`None`
    /// until its first step).
    struct Run {
        name: String,
        links: Option<RunLinks>,
    }

    /// The arm's links a run draws.
    #[derive(Default)]
    struct RunLinks {
        /// Links with any geometry: they get a transform per step.
        drawn: Vec<String>,
        /// Links the description gives visuals: the scene view hides their collision shapes.
        with_visuals: Vec<String>,
    }

    /// The layout the recording opens with: a tab per run (`setting/metric`), each with the
    /// scene in 3-D (the arm as its visuals show it, or tabbed beside it, as it collides) beside
    /// the run's physics series over simulated time, its tuning cost per evaluation and its
    /// outcome.
    fn blueprint(runs: &[Run]) -> Blueprint {
        let tabs =
            runs.iter().map(|run| {
                let name = run.name.as_str();
                let base = format!("/world/runs/{name}");
                let contents = [
                    "+ /world/**".to_string(),
                    "- /world/runs/**".to_string(),
                    format!("+ {base}/**"),
                ];
                let visual_links = run.links.iter().flat_map(|l| &l.with_visuals);
                let scene = Spatial3DView::new(format!("{name}: scene"))
                    .with_origin("/world")
                    .with_contents(
                        contents.iter().cloned().chain(
                            visual_links
                                .clone()
                                .map(|link| format!("- {base}/arm/{link}/collision/**")),
                        ),
                    );
                let collision =
                    Spatial3DView::new(format!("{name}: collision geometry"))
                        .with_origin("/world")
                        .with_contents(contents.iter().cloned().chain(
                            visual_links.map(|link| format!("- {base}/arm/{link}/visual/**")),
                        ));
                let physics = TimeSeriesView::new(format!("{name}: physics over sim_time"))
                    .with_origin(base.as_str())
                    .with_contents([format!("+ {base}/**"), format!("- {base}/tuning/**")]);
                // the cost per evaluation is static (one bar each): a series on another
                // timeline than the time panel's would leave the view empty
                let tuning = BarChartView::new(format!("{name}: tuning cost per evaluation"))
                    .with_origin(format!("{base}/tuning"));
                let outcome = TextDocumentView::new(format!("{name}: outcome"))
                    .with_origin(format!("{base}/outcome"));
                Horizontal::new([
                    Tabs::new([scene.into(), collision.into()]).into(),
                    Vertical::new([physics.into(), tuning.into(), outcome.into()]).into(),
                ])
                .with_name(name)
                .with_column_shares([3.0, 2.0])
                .into()
            });
        Blueprint::new(Tabs::new(tabs)).with_time_panel(TimePanel::new().with_timeline("sim_time"))
    }

    fn points(trajectory: &lfd_core::Trajectory) -> Vec<[f32; 3]> {
        let p = trajectory.positions();
        (0..p.ncols())
            .map(|k| [p[(0, k)] as f32, p[(1, k)] as f32, p[(2, k)] as f32])
            .collect()
    }

    impl Active {
        pub fn new(path: &Path) -> Result<Self> {
            let output = lfd_core::io::StagedOutput::new(path)?;
            if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                std::fs::create_dir_all(dir).map_err(|source| VizError::Io {
                    path: dir.display().to_string(),
                    source,
                })?;
            }
            let stream = RecordingStreamBuilder::new("autolfd")
                .save(output.path())
                .map_err(|e| {
                    VizError::Recording(format!(
                        "opening {} for the Rerun recording: {e}",
                        output.path().display()
                    ))
                })?;
            Ok(Self {
                stream,
                output,
                step: 0,
                runs: Vec::new(),
                error: None,
            })
        }

        fn keep(&mut self, result: Result<(), rerun::RecordingStreamError>) {
            if let Err(e) = result
                && self.error.is_none()
            {
                self.error = Some(VizError::Recording(format!(
                    "writing the Rerun recording: {e}"
                )));
            }
        }

        /// The links drawn for the current run (none before its first step).
        fn links(&self) -> &[String] {
            self.runs
                .last()
                .and_then(|r| r.links.as_ref())
                .map_or(&[], |l| l.drawn.as_slice())
        }

        pub fn static_scene(&mut self, demos: &[lfd_core::Trajectory]) -> Result<()> {
            self.stream
                .log_static("world", &rerun::ViewCoordinates::RIGHT_HAND_Z_UP())?;
            self.stream.log_static(
                "world/demo",
                &LineStrips3D::new(demos.iter().map(points))
                    .with_colors([rgb(DEMO)])
                    .with_radii([0.002]),
            )?;
            Ok(())
        }

        pub fn begin_run(
            &mut self,
            name: &str,
            boxes: &StaticBoxes,
            desired: &[(&str, [f64; 3])],
            arrows: &StaticArrows,
        ) -> Result<()> {
            self.step = 0;
            self.runs.push(Run {
                name: name.to_string(),
                links: None,
            });
            self.stream.reset_time();
            let base = format!("world/runs/{name}");
            let f = |v: &[f64; 3]| [v[0] as f32, v[1] as f32, v[2] as f32];
            for (entity, centres, halves, rotations) in boxes {
                let mut shapes = Boxes3D::from_centers_and_half_sizes(
                    centres.iter().map(f),
                    halves.iter().map(f),
                );
                if !rotations.is_empty() {
                    shapes = shapes.with_quaternions(rotations.iter().map(|q| {
                        rerun::Quaternion::from_xyzw([
                            q[0] as f32,
                            q[1] as f32,
                            q[2] as f32,
                            q[3] as f32,
                        ])
                    }));
                }
                self.stream.log_static(
                    format!("{base}/{entity}"),
                    &shapes
                        .with_colors([rgb(BLOCK)])
                        .with_fill_mode(rerun::FillMode::Solid),
                )?;
            }
            for (entity, origin, vector) in arrows {
                self.stream.log_static(
                    format!("{base}/{entity}"),
                    &Arrows3D::from_vectors([f(vector)])
                        .with_origins([f(origin)])
                        .with_colors([rgb(DEMO)])
                        .with_labels([entity.to_string()]),
                )?;
            }
            self.stream.log_static(
                format!("{base}/desired"),
                &Points3D::new(desired.iter().map(|(_, p)| f(p)))
                    .with_radii([0.006])
                    .with_labels(desired.iter().map(|(l, _)| l.to_string())),
            )?;
            Ok(())
        }

        /// Logs the arm's fixed geometry, once per run: each link's visuals under
        /// `arm/<link>/visual/<k>`, its collision shapes under `arm/<link>/collision`, an
        /// attached tool under `arm/<link>/tool`. Returns the links drawn.
        fn log_shapes(&mut self, base: &str, frame: &SceneFrame<'_>) -> Result<RunLinks> {
            let world = frame.world;
            // the error names the link and the file whose visual could not be read
            let visuals = world.link_visuals()?;
            let mut links = RunLinks::default();
            for (link, colliders) in &world.arm.colliders {
                let path = format!("{base}/arm/{link}");
                let (tool, arm): (Vec<ColliderHandle>, Vec<ColliderHandle>) =
                    colliders.iter().partition(|h| world.arm.tool.contains(h));
                let described = world
                    .description
                    .links
                    .iter()
                    .any(|l| l.name == *link && !l.collision.is_empty());
                // a link of the URDF whose every collider is the tool's is the tool the chain
                // carries past its last joint; other tool colliders are the bar a scenario
                // attached, riding on its link's transform
                let tool_link = arm.is_empty() && described;
                let (own, attached) = if tool_link {
                    (tool, Vec::new())
                } else {
                    (arm, tool)
                };
                let color = rgb(if tool_link { TOOL } else { ARM });
                self.log_collider_shapes(&format!("{path}/collision"), world, &own, color)?;
                self.log_collider_shapes(&format!("{path}/tool"), world, &attached, rgb(TOOL))?;
                let parts = visuals.get(link);
                if let Some(parts) = parts {
                    self.log_visuals(&format!("{path}/visual"), parts, color)?;
                    links.with_visuals.push(link.clone());
                }
                if !colliders.is_empty() || parts.is_some() {
                    links.drawn.push(link.clone());
                }
            }
            links.drawn.sort();
            links.with_visuals.sort();
            Ok(links)
        }

        /// Draws a link's visuals `parts` under `path`, each at `path/<k>` with its origin as a
        /// static transform; parts without a colour of their own take `fallback`.
        fn log_visuals(
            &mut self,
            path: &str,
            parts: &[sim::visual::Visual],
            fallback: Color,
        ) -> Result<(), rerun::RecordingStreamError> {
            use sim::visual::VisualGeometry;
            for (k, part) in parts.iter().enumerate() {
                let entity = format!("{path}/{k}");
                let color = part.rgba.map_or(fallback, |[r, g, b, a]| {
                    let byte = |v: f32| (v * 255.0).round() as u8;
                    Color::from_unmultiplied_rgba(byte(r), byte(g), byte(b), byte(a))
                });
                let t = part.origin.translation.vector;
                let q = part.origin.rotation.quaternion();
                self.stream.log_static(
                    entity.as_str(),
                    &Transform3D::from_translation_rotation(
                        [t.x as f32, t.y as f32, t.z as f32],
                        rerun::Quaternion::from_xyzw([
                            q.i as f32, q.j as f32, q.k as f32, q.w as f32,
                        ]),
                    ),
                )?;
                match &part.geometry {
                    VisualGeometry::Box { half_extents: h } => self.stream.log_static(
                        entity.as_str(),
                        &Boxes3D::from_half_sizes([[h.x as f32, h.y as f32, h.z as f32]])
                            .with_colors([color])
                            .with_fill_mode(rerun::FillMode::Solid),
                    )?,
                    VisualGeometry::Cylinder { radius, length } => self.stream.log_static(
                        entity.as_str(),
                        &Cylinders3D::from_lengths_and_radii([*length as f32], [*radius as f32])
                            .with_colors([color])
                            .with_fill_mode(rerun::FillMode::Solid),
                    )?,
                    VisualGeometry::Capsule { radius, length } => {
                        let half = 0.5 * *length as f32;
                        self.stream.log_static(
                            entity.as_str(),
                            &Capsules3D::from_endpoints_and_radii(
                                [[0.0, 0.0, -half]],
                                [[0.0, 0.0, half]],
                                [*radius as f32],
                            )
                            .with_colors([color])
                            .with_fill_mode(rerun::FillMode::Solid),
                        )?
                    }
                    VisualGeometry::Sphere { radius } => self.stream.log_static(
                        entity.as_str(),
                        &Ellipsoids3D::from_radii([*radius as f32])
                            .with_colors([color])
                            .with_fill_mode(rerun::FillMode::Solid),
                    )?,
                    VisualGeometry::Mesh(mesh) => self.stream.log_static(
                        entity.as_str(),
                        &Mesh3D::new(mesh.vertices.iter().copied())
                            .with_vertex_normals(mesh.normals.iter().copied())
                            .with_triangle_indices(mesh.triangles.iter().copied())
                            .with_albedo_factor(color.0),
                    )?,
                }
            }
            Ok(())
        }

        /// Draws the colliders `handles` (poses relative to their body) at entity `path`.
        fn log_collider_shapes(
            &mut self,
            path: &str,
            world: &sim::world::World,
            handles: &[ColliderHandle],
            color: Color,
        ) -> Result<(), rerun::RecordingStreamError> {
            {
                let (mut capsules, mut boxes) = (Vec::new(), Vec::new());
                let mut mesh = (Vec::new(), Vec::new());
                for handle in handles {
                    let Some(collider) = world.physics.colliders.get(*handle) else {
                        continue;
                    };
                    let local = collider.position_wrt_parent().copied().unwrap_or_default();
                    match collider.shape().shape_type() {
                        ShapeType::Capsule => {
                            if let Some(c) = collider.shape().as_capsule() {
                                let a = local.transform_point(c.segment.a);
                                let b = local.transform_point(c.segment.b);
                                capsules.push((a, b, c.radius));
                            }
                        }
                        ShapeType::Cuboid => {
                            if let Some(c) = collider.shape().as_cuboid() {
                                boxes.push((local, c.half_extents));
                            }
                        }
                        _ => triangles_of(collider.shape(), &local, &mut mesh),
                    }
                }
                if !capsules.is_empty() {
                    self.stream.log_static(
                        format!("{path}/capsules"),
                        &Capsules3D::from_endpoints_and_radii(
                            capsules.iter().map(|c| [c.0.x, c.0.y, c.0.z]),
                            capsules.iter().map(|c| [c.1.x, c.1.y, c.1.z]),
                            capsules.iter().map(|c| c.2),
                        )
                        .with_colors([color]),
                    )?;
                }
                if !mesh.1.is_empty() {
                    self.stream.log_static(
                        format!("{path}/mesh"),
                        &Mesh3D::new(mesh.0)
                            .with_triangle_indices(mesh.1)
                            .with_albedo_factor(color.0),
                    )?;
                }
                if !boxes.is_empty() {
                    self.stream.log_static(
                        format!("{path}/boxes"),
                        &Boxes3D::from_centers_and_half_sizes(
                            boxes
                                .iter()
                                .map(|b| [b.0.translation.x, b.0.translation.y, b.0.translation.z]),
                            boxes.iter().map(|b| [b.1.x, b.1.y, b.1.z]),
                        )
                        .with_quaternions(boxes.iter().map(|b| {
                            let q = b.0.rotation;
                            rerun::Quaternion::from_xyzw([q.x, q.y, q.z, q.w])
                        }))
                        .with_colors([color])
                        .with_fill_mode(rerun::FillMode::Solid),
                    )?;
                }
            }
            Ok(())
        }

        fn log_step(
            &mut self,
            base: &str,
            frame: &SceneFrame<'_>,
        ) -> Result<(), rerun::RecordingStreamError> {
            self.stream.set_duration_secs("sim_time", frame.time);
            for link in self.links().to_vec() {
                let Some(pose) = frame.world.link_pose(&link) else {
                    continue;
                };
                let t = pose.translation.vector;
                let q = pose.rotation.quaternion();
                self.stream.log(
                    format!("{base}/arm/{link}"),
                    &Transform3D::from_translation_rotation(
                        [t.x as f32, t.y as f32, t.z as f32],
                        rerun::Quaternion::from_xyzw([
                            q.i as f32, q.j as f32, q.k as f32, q.w as f32,
                        ]),
                    ),
                )?;
            }
            let p = |v: &nalgebra::Point3<f64>| [v.x as f32, v.y as f32, v.z as f32];
            self.stream.log(
                format!("{base}/target"),
                &Points3D::new([p(&frame.target)])
                    .with_radii([0.003])
                    .with_colors([rgb(ADAPTED)]),
            )?;
            self.stream.log(
                format!("{base}/tip"),
                &Points3D::new([p(&frame.tip)])
                    .with_radii([0.003])
                    .with_colors([rgb(TOOL)]),
            )?;
            for (entity, origin, vector) in &frame.axes {
                let v = |a: &nalgebra::Vector3<f64>| [a.x as f32, a.y as f32, a.z as f32];
                self.stream.log(
                    format!("{base}/{entity}"),
                    &Arrows3D::from_vectors([v(&(vector * crate::task::AXIS_ARROW))])
                        .with_origins([p(origin)])
                        .with_colors([rgb(TOOL)]),
                )?;
            }
            for (entity, pose, half) in &frame.objects {
                let t = pose.translation.vector;
                let q = pose.rotation.quaternion();
                self.stream.log(
                    format!("{base}/{entity}"),
                    &Boxes3D::from_centers_and_half_sizes(
                        [[t.x as f32, t.y as f32, t.z as f32]],
                        [[half[0] as f32, half[1] as f32, half[2] as f32]],
                    )
                    .with_quaternions([rerun::Quaternion::from_xyzw([
                        q.i as f32, q.j as f32, q.k as f32, q.w as f32,
                    ])])
                    .with_colors([rgb(ADAPTED)])
                    .with_fill_mode(rerun::FillMode::Solid),
                )?;
            }
            self.stream.log(
                format!("{base}/contacts"),
                &Points3D::new(frame.contacts.iter().map(p))
                    .with_radii([0.002])
                    .with_colors([Color::from_rgb(255, 0, 255)]),
            )?;
            Ok(())
        }

        pub fn frame(&mut self, name: &str, frame: &SceneFrame<'_>) {
            let base = format!("world/runs/{name}");
            if self.runs.last().is_some_and(|r| r.links.is_none()) {
                let links = self.log_shapes(&base, frame).unwrap_or_else(|e| {
                    self.error.get_or_insert(e);
                    RunLinks::default()
                });
                if let Some(run) = self.runs.last_mut() {
                    run.links = Some(links);
                }
            }
            // Scalars at every step: contact events are short.
            self.stream.set_duration_secs("sim_time", frame.time);
            for (scalar, value) in &frame.scalars {
                let result = self
                    .stream
                    .log(format!("{base}/{scalar}"), &Scalars::single(*value));
                self.keep(result);
            }
            if self.step.is_multiple_of(10) || !frame.contacts.is_empty() {
                let result = self.log_step(&base, frame);
                self.keep(result);
            }
            self.step += 1;
        }

        pub fn end_run(
            &mut self,
            name: &str,
            adapted: Option<&lfd_core::Trajectory>,
            costs: &[f64],
            frame: Option<&lfd_core::TaskFrame>,
            outcome: &str,
        ) -> Result<()> {
            let base = format!("world/runs/{name}");
            self.stream.reset_time();
            self.stream.log_static(
                format!("{base}/outcome"),
                &TextDocument::from_markdown(outcome),
            )?;
            if let Some(frame) = frame {
                // The task frame's x, y and z axes, 8 cm long, at its origin.
                let o = frame.origin();
                let origin = [o[0] as f32, o[1] as f32, o[2] as f32];
                let axes: Vec<[f32; 3]> = (0..3)
                    .map(|k| {
                        let a = frame.rotation().column(k) * 0.08;
                        [a[0] as f32, a[1] as f32, a[2] as f32]
                    })
                    .collect();
                self.stream.log_static(
                    format!("{base}/task_frame"),
                    &Arrows3D::from_vectors(axes)
                        .with_origins([origin; 3])
                        .with_colors([rgb([230, 120, 0]), rgb([44, 160, 44]), rgb([148, 103, 189])])
                        .with_labels(["x", "y", "z"]),
                )?;
            }
            if let Some(adapted) = adapted {
                self.stream.log_static(
                    format!("{base}/adapted"),
                    &LineStrips3D::new([points(adapted)])
                        .with_colors([rgb(ADAPTED)])
                        .with_radii([0.002]),
                )?;
            }
            // evaluations whose cost is not finite (a failed adaptation) leave a gap
            let evaluated: Vec<(f64, f64)> = costs
                .iter()
                .enumerate()
                .filter(|(_, c)| c.is_finite())
                .map(|(i, c)| (i as f64, *c))
                .collect();
            if !evaluated.is_empty() {
                self.stream.log_static(
                    format!("{base}/tuning/cost"),
                    &BarChart::new(evaluated.iter().map(|e| e.1).collect::<Vec<_>>())
                        .with_abscissa(evaluated.iter().map(|e| e.0).collect::<Vec<_>>())
                        .with_color(rgb(ADAPTED)),
                )?;
            }
            if let Some(e) = self.error.take() {
                return Err(e);
            }
            Ok(())
        }

        pub fn finish(self) -> Result<()> {
            blueprint(&self.runs)
                .send(&self.stream, BlueprintActivation::default())
                .map_err(|e| VizError::Recording(format!("writing the Rerun blueprint: {e}")))?;
            self.stream
                .flush_blocking()
                .map_err(|e| VizError::Recording(format!("flushing the Rerun recording: {e}")))?;
            drop(self.stream);
            self.output.commit()?;
            Ok(())
        }
    }
}
