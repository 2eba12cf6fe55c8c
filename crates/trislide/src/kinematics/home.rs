//! The constructors of [`Platform`]: validate and assemble (in `geometry`), then check that the
//! machine reaches its own home pose with every limit, and record the spherical joints' cone
//! axes (the legs' directions at home, in `{P}`).

use crate::error::Result;
use crate::geometry::{ExplicitGeometry, Limits, Platform, SymmetricGeometry, invalid};
use crate::kinematics::inverse::inverse_kinematics;
use crate::pose::Pose;

impl Platform {
    /// The built-in default machine: the paper's optimum A1 B2 C2 D3, no optional limits.
    #[must_use]
    #[allow(clippy::missing_panics_doc)]
    pub fn paper_optimum() -> Self {
        #[allow(clippy::expect_used)]
        Self::from_geometry(
            "paper-optimum",
            SymmetricGeometry::PAPER_OPTIMUM,
            Limits::default(),
        )
        .expect("the paper's optimum is a valid platform")
    }

    /// Builds the symmetric machine of SPEC.md from its parameters.
    ///
    /// # Errors
    /// [`crate::Error::InvalidPlatform`] naming the description key at fault when a size is
    /// not finite or not positive, when the slideways would overlap, or when home is
    /// unreachable.
    pub fn from_geometry(
        name: impl Into<String>,
        geometry: SymmetricGeometry,
        limits: Limits,
    ) -> Result<Self> {
        let explicit = geometry.to_explicit()?;
        let platform = Self::assemble(name.into(), explicit, Some(geometry), limits, "geometry")?;
        check_home(platform, "geometry")
    }

    /// Builds a machine from its explicit form.
    ///
    /// # Errors
    /// [`crate::Error::InvalidPlatform`] naming the description key at fault (under
    /// `explicit.`) when a point is not finite, a slideway is degenerate or vertical, a size is
    /// not positive, the platform joints coincide, or home is unreachable.
    pub fn from_explicit(
        name: impl Into<String>,
        geometry: ExplicitGeometry,
        limits: Limits,
    ) -> Result<Self> {
        let platform = Self::assemble(name.into(), geometry, None, limits, "explicit")?;
        check_home(platform, "explicit")
    }
}

/// Home must be reachable, first on the joint ranges alone (which fixes the cone axes: the home
/// leg axes, in `{P}` = `{B}` orientation at home), then with every limit.
fn check_home(mut platform: Platform, table: &str) -> Result<Platform> {
    let key = |k: &str| format!("{table}.{k}");
    let limits = std::mem::take(&mut platform.limits);
    let home = inverse_kinematics(&platform, &Pose::HOME)
        .map_err(|e| invalid(&key("home_height_mm"), format!("home pose: {e}")))?;
    platform.cone_axes = [home.legs[0].axis, home.legs[1].axis, home.legs[2].axis];
    platform.limits = limits;
    let home = inverse_kinematics(&platform, &Pose::HOME)
        .map_err(|e| invalid(&key("home_height_mm"), format!("home pose: {e}")))?;
    if let Some(v) = home.violations.first() {
        let field = if v.limit.is_optional() {
            format!("limits.{}", v.limit.description_key())
        } else if table == "explicit" && v.limit.is_slide() {
            key("slideway_ends_mm")
        } else {
            key(v.limit.description_key())
        };
        return Err(invalid(
            &field,
            format!(
                "the platform cannot reach its own home pose: {}",
                home.violations
                    .iter()
                    .map(ToString::to_string)
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
        ));
    }
    Ok(platform)
}
