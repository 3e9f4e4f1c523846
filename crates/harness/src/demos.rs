//! Where a command's demonstrations come from — a file or the project's handwriting letters
//! ([`Demos`]) — and the desired points given as text ([`DesiredPoints`], [`parse_point`],
//! [`parse_via`]); [`Demos::fit`] fits either primitive to them. With the `clap` feature both
//! are command-line flag groups.

use std::path::PathBuf;

use lfd_core::gmm::GmmConfig;
use lfd_core::gmr::{self, DEFAULT_REFERENCE_POINTS};
use lfd_core::io;
use lfd_core::kmp::KmpConfig;
use lfd_core::letters::Handwriting;
use lfd_core::pose::{
    PoseConstraints, PoseKmp, PoseTrajectory, PoseWaypoint, position_constraints, position_part,
    tangent_constraints, tangent_part,
};
use lfd_core::{Constraints, Limits, Trajectory, ViaPoint, Waypoint};
use nalgebra::DVector;
use tuner::{FittedPrimitive, PrimitiveKind};

use crate::error::{HarnessError, Result};

fn invalid(message: String) -> HarnessError {
    HarnessError::Invalid(message)
}

/// Demonstration source flags shared by every command that adapts.
#[derive(Clone, Debug)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct Demos {
    /// Built-in handwriting letter (A, G, …) used when no --demos file is given.
    #[cfg_attr(feature = "clap", arg(long, default_value = "A"))]
    pub letter: char,
    /// Demonstrations from a file: .mat (PbDlib letters layout), .csv or .npy.
    #[cfg_attr(feature = "clap", arg(long))]
    pub demos: Option<PathBuf>,
    /// The --demos file holds poses (`t,x,y,z,qw,qx,qy,qz`; NPY/MAT: seven coordinates per
    /// sample, the quaternion scalar first): position and orientation are adapted, and desired
    /// points are given as X,Y,Z/QW,QX,QY,QZ.
    #[cfg_attr(feature = "clap", arg(long, requires = "demos"))]
    pub poses: bool,
    /// Which demonstration the DMP uses (0-based).
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0))]
    pub demo_index: usize,
    /// How many demonstrations KMP's GMM uses.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 5))]
    pub n_demos: usize,
    /// Seed of the built-in handwriting generator.
    #[cfg_attr(feature = "clap", arg(long, default_value_t = 0))]
    pub demo_seed: u64,
    /// Resample every demonstration evenly in time to N points (for recordings longer than a
    /// primitive can factor; off by default).
    #[cfg_attr(feature = "clap", arg(long))]
    pub resample: Option<usize>,
}

impl Demos {
    /// All demonstrations: the file's, or 10 built-in ones of the letter.
    pub fn load_all(&self) -> Result<Vec<Trajectory>> {
        let demos = match &self.demos {
            Some(path) => io::load_demos(path)?,
            None => Handwriting::default().demos(self.letter, 10, self.demo_seed)?,
        };
        match self.resample {
            None => Ok(demos),
            Some(n) if (3..=lfd_core::linalg::MAX_DENSE_SYSTEM).contains(&n) => {
                demos.iter().map(|d| Ok(d.resample(n)?)).collect()
            }
            Some(n) => Err(invalid(format!(
                "--resample {n}: resample to between 3 and {} points",
                lfd_core::linalg::MAX_DENSE_SYSTEM
            ))),
        }
    }

    /// The one demonstration a DMP learns from.
    pub fn single(&self) -> Result<Trajectory> {
        let mut all = self.load_all()?;
        if self.demo_index >= all.len() {
            return Err(invalid(format!(
                "--demo-index {} but {} holds {} demonstrations",
                self.demo_index,
                self.describe(),
                all.len()
            )));
        }
        Ok(all.swap_remove(self.demo_index))
    }

    /// The first `--n-demos` demonstrations.
    pub fn several(&self) -> Result<Vec<Trajectory>> {
        let all = self.load_all()?;
        if self.n_demos == 0 {
            return Err(invalid("--n-demos must be at least 1".into()));
        }
        if all.len() < self.n_demos {
            return Err(invalid(format!(
                "--n-demos {} but {} holds only {} demonstrations",
                self.n_demos,
                self.describe(),
                all.len()
            )));
        }
        Ok(all.into_iter().take(self.n_demos).collect())
    }

    /// The DMP learned from `demo` (this source's `--demo-index`), a failure naming both.
    pub fn fit_dmp(
        &self,
        demo: &Trajectory,
        scaling: lfd_core::ForcingScaling,
    ) -> Result<lfd_core::GpDmp> {
        lfd_core::GpDmp::fit_scaled(demo, scaling).map_err(|e| {
            // the library says what is wrong; which flag fixes it is the command line's to say
            let fix = if matches!(e, lfd_core::LfdError::TooLarge { .. }) {
                " (pass --resample N)"
            } else {
                ""
            };
            invalid(format!(
                "fitting the DMP to demonstration {} of {}{fix}: {e}",
                self.demo_index,
                self.describe()
            ))
        })
    }

    /// Every pose demonstration of the --demos file (resampled as --resample says).
    pub fn load_poses(&self) -> Result<Vec<PoseTrajectory>> {
        let path = self
            .demos
            .as_ref()
            .ok_or_else(|| invalid("--poses needs a --demos file".into()))?;
        let poses = io::load_poses(path)?;
        match self.resample {
            None => Ok(poses),
            Some(n) => poses.iter().map(|p| Ok(p.resample(n)?)).collect(),
        }
    }

    /// A human-readable name of the source.
    pub fn describe(&self) -> String {
        match &self.demos {
            Some(p) => p.display().to_string(),
            None => format!("built-in letter {}", self.letter),
        }
    }
}

/// The desired-point flags shared by `adapt` and `tune`.
#[derive(Clone, Debug, Default)]
#[cfg_attr(feature = "clap", derive(clap::Args))]
pub struct DesiredPoints {
    /// New start X,Y[,Z], or X,Y,Z/QW,QX,QY,QZ with --poses (DMP default: the
    /// demonstration's; KMP: the reference's stays).
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub start: Option<String>,
    /// New end X,Y[,Z], or X,Y,Z/QW,QX,QY,QZ with --poses (DMP default: the demonstration's;
    /// KMP: the reference's stays).
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub end: Option<String>,
    /// Via-point T:X,Y or T:X,Y;VX,VY, or T:X,Y,Z/QW,QX,QY,QZ with --poses (KMP; time in
    /// seconds of the demonstration's clock); repeatable.
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub via: Vec<String>,
    /// Position bounds every adaptation keeps, `AXIS>=V` or `AXIS<=V` comma-separated (axes
    /// x, y, z or x0, x1, …), optionally `@T0:T1` (seconds of the demonstration's clock) for
    /// all of them: `--bounds "x>=-4,x<=10,y>=-4@0.5:1.5"`; repeatable.
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub bounds: Vec<String>,
    /// Velocity bounds, as --bounds (units per second): `--velocity-bounds "x>=-32,y>=-20"`.
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub velocity_bounds: Vec<String>,
    /// A half-space of positions `N1,N2[,N3]>=C` (n·x >= c), optionally `@T0:T1`; repeatable.
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub halfspace: Vec<String>,
    /// A plane of positions `N1,N2[,N3]=C` (n·x = c), optionally `@T0:T1`; repeatable.
    #[cfg_attr(feature = "clap", arg(long, allow_hyphen_values = true))]
    pub plane: Vec<String>,
}

impl DesiredPoints {
    /// The constraints these flags describe; see [`constraints_from`].
    pub fn constraints(&self, demo: &Trajectory, fill_endpoints: bool) -> Result<Constraints> {
        constraints_from(&self.start, &self.end, &self.via, demo, fill_endpoints)
    }

    /// The limits of --bounds, --velocity-bounds, --halfspace and --plane for `dim`-D
    /// demonstrations.
    pub fn limits(&self, dim: usize) -> Result<Limits> {
        use lfd_core::Quantity::{Position, Velocity};
        let mut all = Limits::none();
        let tagged = |flag: &str, text: &str, e: lfd_core::LfdError| {
            invalid(format!("{flag} \"{text}\": {e}"))
        };
        for (flag, texts, quantity) in [
            ("--bounds", &self.bounds, Position),
            ("--velocity-bounds", &self.velocity_bounds, Velocity),
        ] {
            for t in texts {
                let l = Limits::parse_bounds(t, quantity, dim).map_err(|e| tagged(flag, t, e))?;
                all = all.and(l);
            }
        }
        for (flag, texts, equal) in [
            ("--halfspace", &self.halfspace, false),
            ("--plane", &self.plane, true),
        ] {
            for t in texts {
                let l = Limits::parse_half_space(t, Position, dim, equal)
                    .map_err(|e| tagged(flag, t, e))?;
                all = all.and(l);
            }
        }
        Ok(all)
    }
}

/// Builds the constraints from the flags. With `fill_endpoints` (DMP), the demonstration's own
/// start and end stand in for those not given; otherwise (KMP) they stay unconstrained and the
/// reference's own points remain.
pub fn constraints_from(
    start: &Option<String>,
    end: &Option<String>,
    via: &[String],
    demo: &Trajectory,
    fill_endpoints: bool,
) -> Result<Constraints> {
    let endpoint = |given: &Option<String>, own: DVector<f64>| -> Result<Option<Waypoint>> {
        Ok(match given {
            Some(s) => Some(Waypoint::position(parse_point(s)?)),
            None if fill_endpoints => Some(Waypoint::position(own)),
            None => None,
        })
    };
    let start = endpoint(start, demo.start())?;
    let end = endpoint(end, demo.end())?;
    let via = via
        .iter()
        .map(|v| {
            let v = parse_via(v)?;
            Ok(ViaPoint {
                t: v.t,
                point: Waypoint {
                    position: v.position,
                    velocity: v.velocity,
                    covariance: None,
                },
            })
        })
        .collect::<Result<Vec<_>>>()?;
    let c = Constraints { start, via, end };
    c.validate(demo.dim(), demo.start_time(), demo.end_time())?;
    Ok(c)
}

impl Demos {
    /// The primitive `model` fitted to these demonstrations with the desired points `points`
    /// gives, and the demonstrations it was fitted to (for figures). A DMP takes the
    /// `--demo-index`-th demonstration and its own start and end where none is given; KMP the
    /// first `--n-demos`, its GMR reference keeping its own points where none is given.
    pub fn fit(
        &self,
        model: PrimitiveKind,
        scaling: lfd_core::ForcingScaling,
        points: &DesiredPoints,
    ) -> Result<(FittedPrimitive, Vec<Trajectory>)> {
        let (primitive, demos) = self.fit_points(model, scaling, points)?;
        let dim = primitive.reference().dim();
        let limits = points.limits(dim)?;
        Ok((primitive.with_limits(limits)?, demos))
    }

    fn fit_points(
        &self,
        model: PrimitiveKind,
        scaling: lfd_core::ForcingScaling,
        points: &DesiredPoints,
    ) -> Result<(FittedPrimitive, Vec<Trajectory>)> {
        if self.poses {
            return self.fit_poses(model, scaling, points);
        }
        match model {
            PrimitiveKind::Dmp => {
                let demo = self.single()?;
                let c = points.constraints(&demo, true)?;
                if !c.via.is_empty() {
                    return Err(invalid(
                        "--via is not supported by --model dmp (a DMP adapts start and end \
                         only); use --model kmp"
                            .into(),
                    ));
                }
                let dmp = self.fit_dmp(&demo, scaling)?;
                Ok((FittedPrimitive::from_dmp(dmp, &c)?, vec![demo]))
            }
            PrimitiveKind::Kmp => {
                let demos = self.several()?;
                let reference = gmr::reference_from_demos(
                    &demos,
                    &GmmConfig::default(),
                    DEFAULT_REFERENCE_POINTS,
                )?;
                let c = points.constraints(&reference.mean, false)?;
                let kmp = FittedPrimitive::kmp(&reference, &c, KmpConfig::default())?;
                Ok((kmp, demos))
            }
        }
    }
}

impl Demos {
    /// [`Demos::fit`] on pose demonstrations: the primitive works in pose coordinates (6-D,
    /// [`lfd_core::pose::PoseCoordinates`]), and the demonstrations come back in them.
    fn fit_poses(
        &self,
        model: PrimitiveKind,
        scaling: lfd_core::ForcingScaling,
        points: &DesiredPoints,
    ) -> Result<(FittedPrimitive, Vec<Trajectory>)> {
        let poses = self.load_poses()?;
        let constraints = points.pose_constraints()?;
        let chosen: Vec<PoseTrajectory> = match model {
            PrimitiveKind::Dmp => {
                if !constraints.via.is_empty() {
                    return Err(invalid(
                        "--via is not supported by --model dmp (a DMP adapts start and end \
                         only); use --model kmp"
                            .into(),
                    ));
                }
                let demo = poses.get(self.demo_index).ok_or_else(|| {
                    invalid(format!(
                        "--demo-index {} but {} holds {} demonstrations",
                        self.demo_index,
                        self.describe(),
                        poses.len()
                    ))
                })?;
                vec![demo.clone()]
            }
            PrimitiveKind::Kmp => {
                if self.n_demos == 0 || poses.len() < self.n_demos {
                    return Err(invalid(format!(
                        "--n-demos {} but {} holds {} demonstrations",
                        self.n_demos,
                        self.describe(),
                        poses.len()
                    )));
                }
                poses.into_iter().take(self.n_demos).collect()
            }
        };
        let primitive = match model {
            PrimitiveKind::Dmp => FittedPrimitive::pose_dmp(&chosen[0], scaling, &constraints)
                .map_err(|e| {
                    invalid(format!(
                        "fitting the pose DMP to demonstration {} of {}: {e}",
                        self.demo_index,
                        self.describe()
                    ))
                })?,
            PrimitiveKind::Kmp => FittedPrimitive::pose_kmp(PoseKmp::new(
                &chosen,
                &constraints,
                &GmmConfig::default(),
                DEFAULT_REFERENCE_POINTS,
                KmpConfig::default(),
            )?),
        };
        let coordinates = primitive
            .pose_coordinates()
            .expect("a pose primitive has pose coordinates");
        let demos = chosen
            .iter()
            .enumerate()
            .map(|(i, d)| Ok(coordinates.encode(d, &format!("pose demonstration {i}"))?))
            .collect::<Result<Vec<_>>>()?;
        Ok((primitive, demos))
    }
}

impl DesiredPoints {
    /// The desired poses these flags describe (each `X,Y,Z/QW,QX,QY,QZ`; via `T:` before it).
    pub fn pose_constraints(&self) -> Result<PoseConstraints> {
        Ok(PoseConstraints {
            start: self.start.as_deref().map(parse_pose).transpose()?,
            via: self
                .via
                .iter()
                .map(|v| {
                    let (t, rest) = v.split_once(':').ok_or_else(|| {
                        invalid(format!(
                            "via pose `{v}` should look like T:X,Y,Z/QW,QX,QY,QZ (time in seconds)"
                        ))
                    })?;
                    let t: f64 = t.trim().parse().map_err(|e| {
                        invalid(format!("via pose time `{t}` is not a number: {e}"))
                    })?;
                    Ok((t, parse_pose(rest)?))
                })
                .collect::<Result<Vec<_>>>()?,
            end: self.end.as_deref().map(parse_pose).transpose()?,
        })
    }
}

/// What one figure of an adaptation draws.
pub struct Drawn {
    /// The demonstrations.
    pub demos: Vec<Trajectory>,
    /// The primitive's reference.
    pub reference: Trajectory,
    /// The adaptation.
    pub adapted: Trajectory,
    /// The desired points.
    pub constraints: Constraints,
}

/// What a command shows of one adaptation: for a primitive on poses the position part and the
/// orientation part (rotation vectors at the base, rad) as separate figures, the position and
/// orientation errors apart, and the poses (what a written file holds); for positions,
/// everything as it is.
pub struct Shown {
    /// The positions' figure.
    pub position: Drawn,
    /// The orientations' figure, on poses.
    pub orientation: Option<Drawn>,
    /// Distance from each desired position.
    pub errors: lfd_core::ConstraintErrors,
    /// Geodesic angle (rad) from each desired orientation, on poses.
    pub orientation_errors: Option<lfd_core::ConstraintErrors>,
    /// The adapted poses, on poses.
    pub poses: Option<PoseTrajectory>,
}

impl Shown {
    /// `adapted` by `primitive`, fitted to `demos`, as a command shows it.
    pub fn of(
        primitive: &FittedPrimitive,
        demos: &[Trajectory],
        adapted: &Trajectory,
    ) -> Result<Self> {
        let Some(coordinates) = primitive.pose_coordinates() else {
            return Ok(Shown {
                position: Drawn {
                    demos: demos.to_vec(),
                    reference: primitive.reference().clone(),
                    adapted: adapted.clone(),
                    constraints: primitive.constraints().clone(),
                },
                orientation: None,
                errors: primitive.constraints().errors(adapted),
                orientation_errors: None,
                poses: None,
            });
        };
        let (errors, orientation) = coordinates.errors(primitive.constraints(), adapted)?;
        let tangent = |t: &Trajectory| tangent_part(t, coordinates);
        Ok(Shown {
            position: Drawn {
                demos: demos
                    .iter()
                    .map(position_part)
                    .collect::<lfd_core::Result<_>>()?,
                reference: position_part(primitive.reference())?,
                adapted: position_part(adapted)?,
                constraints: position_constraints(primitive.constraints()),
            },
            orientation: Some(Drawn {
                demos: demos.iter().map(tangent).collect::<lfd_core::Result<_>>()?,
                reference: tangent(primitive.reference())?,
                adapted: tangent(adapted)?,
                constraints: tangent_constraints(primitive.constraints(), coordinates),
            }),
            errors,
            orientation_errors: Some(orientation),
            poses: Some(coordinates.decode(adapted)?),
        })
    }

    /// Writes the adaptation as CSV: poses (`t,x,y,z,qw,qx,qy,qz`) or positions and velocities.
    pub fn write(&self, path: &std::path::Path) -> Result<()> {
        match &self.poses {
            Some(p) => io::csv::write_poses(path, std::slice::from_ref(p))?,
            None => io::csv::write(path, std::slice::from_ref(&self.position.adapted))?,
        }
        Ok(())
    }
}

/// `X,Y,Z/QW,QX,QY,QZ` as a desired pose (the quaternion scalar first, of unit norm within
/// [`lfd_core::pose::UNIT_TOLERANCE`]).
pub fn parse_pose(text: &str) -> Result<PoseWaypoint> {
    let (p, q) = text.split_once('/').ok_or_else(|| {
        invalid(format!(
            "pose `{text}` should look like X,Y,Z/QW,QX,QY,QZ (position, then the quaternion \
             scalar first)"
        ))
    })?;
    let (p, q) = (parse_point(p)?, parse_point(q)?);
    if p.len() != 3 || q.len() != 4 {
        return Err(invalid(format!(
            "pose `{text}` has {} position and {} quaternion values; give X,Y,Z/QW,QX,QY,QZ",
            p.len(),
            q.len()
        )));
    }
    let quaternion = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
    let norm = quaternion.norm();
    if (norm - 1.0).abs() > lfd_core::pose::UNIT_TOLERANCE {
        return Err(invalid(format!(
            "pose `{text}`: the quaternion's norm is {norm:.6}, not 1; give a unit quaternion"
        )));
    }
    Ok(PoseWaypoint::new(
        nalgebra::Vector3::new(p[0], p[1], p[2]),
        nalgebra::UnitQuaternion::new_normalize(quaternion),
    ))
}

/// `X,Y[,Z…]` as a vector.
pub fn parse_point(text: &str) -> Result<DVector<f64>> {
    let values: Vec<f64> = text
        .split(',')
        .map(|s| {
            s.trim()
                .parse::<f64>()
                .map_err(|e| invalid(format!("`{s}` in `{text}` is not a number: {e}")))
        })
        .collect::<Result<_>>()?;
    if values.iter().any(|v| !v.is_finite()) {
        return Err(invalid(format!("`{text}` contains a non-finite value")));
    }
    Ok(DVector::from_vec(values))
}

/// A via-point `T:X,Y[,…]` or `T:X,Y,…;VX,VY,…` (time in seconds, position, optional velocity).
pub struct ViaArg {
    /// Time in seconds.
    pub t: f64,
    /// Position.
    pub position: DVector<f64>,
    /// Velocity, if given after a `;`.
    pub velocity: Option<DVector<f64>>,
}

/// Parses [`ViaArg`].
pub fn parse_via(text: &str) -> Result<ViaArg> {
    let (t, rest) = text.split_once(':').ok_or_else(|| {
        invalid(format!(
            "via-point `{text}` should look like T:X,Y (time in seconds)"
        ))
    })?;
    let t: f64 = t
        .trim()
        .parse()
        .map_err(|e| invalid(format!("via-point time `{t}` is not a number: {e}")))?;
    let (p, v) = match rest.split_once(';') {
        Some((p, v)) => (p, Some(v)),
        None => (rest, None),
    };
    Ok(ViaArg {
        t,
        position: parse_point(p)?,
        velocity: v.map(parse_point).transpose()?,
    })
}

/// How an adaptation kept its limits, as `adapt` and `tune` report it.
#[derive(Clone, Debug, serde::Serialize)]
pub struct LimitReport {
    /// The limits as given.
    pub limits: Vec<String>,
    /// Largest violation of the limited adaptation on the dense check grid.
    pub max_violation: lfd_core::Violation,
    /// The same for the adaptation without limits, at the same `Theta`.
    pub unconstrained_violation: lfd_core::Violation,
    /// How far the limits moved the path from the adaptation without them.
    pub shape_change: ShapeChange,
    /// What the solver did.
    pub enforcement: lfd_core::Enforcement,
    /// The adaptation without limits (for figures).
    #[serde(skip)]
    pub unlimited: Trajectory,
}

/// Distances between two adaptations sample by sample.
#[derive(Clone, Copy, Debug, serde::Serialize)]
pub struct ShapeChange {
    /// RMS distance between matching samples.
    pub rms: f64,
    /// Largest distance.
    pub max: f64,
    /// `rms` over the reference's extent.
    pub relative_rms: f64,
}

impl LimitReport {
    /// The report at `theta`, `None` when `primitive` has no limits.
    pub fn of(primitive: &FittedPrimitive, theta: lfd_core::Theta) -> Result<Option<Self>> {
        let limits = primitive.limits();
        if limits.is_empty() {
            return Ok(None);
        }
        let limited = primitive.adapt_limited(theta, false)?;
        let unlimited = primitive.adapt_unlimited(theta)?;
        let diff = limited.trajectory.positions() - unlimited.positions();
        let distances: Vec<f64> = diff.column_iter().map(|c| c.norm()).collect();
        let rms = (distances.iter().map(|d| d * d).sum::<f64>() / distances.len() as f64).sqrt();
        Ok(Some(LimitReport {
            limits: limits.limits.iter().map(|l| l.label.clone()).collect(),
            max_violation: limited.enforcement.dense,
            unconstrained_violation: limits.violation(&unlimited),
            shape_change: ShapeChange {
                rms,
                max: distances.iter().copied().fold(0.0, f64::max),
                relative_rms: rms / primitive.reference().extent().max(f64::MIN_POSITIVE),
            },
            enforcement: limited.enforcement,
            unlimited,
        }))
    }

    /// One line for a text report.
    pub fn line(&self) -> String {
        format!(
            "limits {}: max violation {:.3e} (position), {:.3e} (velocity) on the dense grid \
             — without them {:.3e}, {:.3e}; shape change RMS {:.4} ({:.2} % of the extent), \
             max {:.4}; {} rows enforced, {} active",
            self.limits.join(" "),
            self.max_violation.position,
            self.max_violation.velocity,
            self.unconstrained_violation.position,
            self.unconstrained_violation.velocity,
            self.shape_change.rms,
            100.0 * self.shape_change.relative_rms,
            self.shape_change.max,
            self.enforcement.rows,
            self.enforcement.active
        )
    }
}
