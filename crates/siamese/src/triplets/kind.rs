//! How a triplet's members were made: [`PositiveKind`] and [`NegativeKind`], with the names
//! reports print (`graded_loop`, `blend_other_letter`, …).

use std::fmt;

use super::distortion::Distortion;

/// How a triplet's positive was made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PositiveKind {
    /// The demonstration mapped onto the new constraints, time-warped a little.
    MappedDemo,
    /// Another demonstration of the same letter, mapped.
    OtherDemo,
    /// The demonstration met at its ends by wide tapers.
    EndpointWarp,
    /// The mapped demonstration under a small low-frequency warp.
    LowFrequencyWarp,
    /// The milder of two severities of one distortion (a graded triplet).
    GradedMilder,
    /// Of a graded GP-DMP pair, the `Theta` that reproduces its own demonstration better.
    DmpMilder,
    /// An adaptation that succeeded in physics.
    PhysicsSuccess,
    /// Made by hand, e.g. in a test.
    Given,
}

impl PositiveKind {
    /// The name reports print.
    pub fn name(self) -> &'static str {
        match self {
            PositiveKind::MappedDemo => "mapped_demo",
            PositiveKind::OtherDemo => "other_demo",
            PositiveKind::EndpointWarp => "endpoint_warp",
            PositiveKind::LowFrequencyWarp => "low_frequency_warp",
            PositiveKind::GradedMilder => "graded_milder",
            PositiveKind::DmpMilder => "dmp_milder",
            PositiveKind::PhysicsSuccess => "physics_success",
            PositiveKind::Given => "given",
        }
    }

    /// Whether the positive is a shape-preserving adaptation, not merely the milder of two
    /// failures.
    pub fn preserves_shape(self) -> bool {
        !matches!(self, PositiveKind::GradedMilder | PositiveKind::DmpMilder)
    }
}

/// A plain negative: what a failed adaptation to the same constraints looks like.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Failure {
    /// Another letter mapped onto the constraints.
    OtherLetter,
    /// The demonstration moved rigidly to the new start, the end met by a jump.
    AbruptEnd,
    /// The demonstration moved rigidly to the new end, the start met by a jump.
    AbruptStart,
    /// The via-point met by a narrow warp.
    NarrowVia,
    /// Every desired point met by a spike a few samples wide.
    SpikedPoints,
    /// A GP-DMP adaptation whose `Theta` lost the shape.
    DmpShapeLost,
    /// A KMP adaptation whose `Theta` lost the shape.
    KmpShapeLost,
    /// A KMP adaptation collapsed toward its prior mean between the desired points.
    KmpCollapse,
    /// The letter shrunk and re-pinned to the constraints.
    Shrunk,
    /// The adaptation under a distortion.
    Distorted(Distortion),
}

impl Failure {
    /// The name reports print.
    pub fn name(self) -> &'static str {
        match self {
            Failure::OtherLetter => "other_letter",
            Failure::AbruptEnd => "abrupt_end",
            Failure::AbruptStart => "abrupt_start",
            Failure::NarrowVia => "narrow_via",
            Failure::SpikedPoints => "spiked_points",
            Failure::DmpShapeLost => "dmp_shape_lost",
            Failure::KmpShapeLost => "kmp_shape_lost",
            Failure::KmpCollapse => "kmp_collapse",
            Failure::Shrunk => "shrunk",
            Failure::Distorted(d) => d.name(),
        }
    }
}

/// How a triplet's negative was made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum NegativeKind {
    /// A plain negative.
    Plain(Failure),
    /// The harsher of two severities of one distortion (a graded triplet).
    Graded(Distortion),
    /// The farther of two blends from a good adaptation toward a plain negative.
    Blend(Failure),
    /// Of a graded GP-DMP pair, the `Theta` that reproduces its own demonstration worse.
    GradedDmp,
    /// An adaptation that failed in physics, by its outcome class (`rim_contact`, …).
    Physics(&'static str),
    /// Made by hand, e.g. in a test.
    Given,
}

impl NegativeKind {
    /// The name reports print; blends toward any distortion share `blend_distortion`.
    pub fn name(self) -> String {
        match self {
            NegativeKind::Plain(failure) => failure.name().to_string(),
            NegativeKind::Graded(d) => format!("graded_{}", d.name()),
            NegativeKind::Blend(Failure::Distorted(_)) => "blend_distortion".to_string(),
            NegativeKind::Blend(failure) => format!("blend_{}", failure.name()),
            NegativeKind::GradedDmp => "graded_dmp".to_string(),
            NegativeKind::Physics(class) => class.to_string(),
            NegativeKind::Given => "given".to_string(),
        }
    }
}

impl fmt::Display for PositiveKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl fmt::Display for NegativeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_the_reports_names() {
        let names: Vec<&str> = Distortion::ALL.iter().map(|d| d.name()).collect();
        assert_eq!(
            names,
            [
                "flattened",
                "oversmoothed",
                "loop",
                "kink",
                "jitter",
                "stretched",
                "squashed"
            ]
        );
        assert_eq!(NegativeKind::Graded(Distortion::Loop).name(), "graded_loop");
        assert_eq!(
            NegativeKind::Blend(Failure::Distorted(Distortion::Kink)).name(),
            "blend_distortion"
        );
        assert_eq!(NegativeKind::Blend(Failure::Shrunk).name(), "blend_shrunk");
        assert_eq!(
            NegativeKind::Plain(Failure::Distorted(Distortion::Jitter)).name(),
            "jitter"
        );
        assert_eq!(
            NegativeKind::Physics("rim_contact").to_string(),
            "rim_contact"
        );
        assert!(PositiveKind::MappedDemo.preserves_shape());
        assert!(!PositiveKind::DmpMilder.preserves_shape());
    }
}
