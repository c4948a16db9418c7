//! Directions and direction samplings (DESIGN §3).

/// A unit direction pointing away from the surface (z > 0), by its polar angle `theta`
/// from +z and azimuth `phi` from +x towards +y, both in radians.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    /// Polar angle from +z, radians.
    pub theta: f64,
    /// Azimuth from +x towards +y, radians.
    pub phi: f64,
}

impl Direction {
    /// A direction from angles in degrees.
    pub fn from_degrees(theta_deg: f64, phi_deg: f64) -> Self {
        Self { theta: theta_deg.to_radians(), phi: phi_deg.to_radians() }
    }

    /// The unit vector (x, y, z).
    pub fn to_vec(self) -> [f64; 3] {
        let (st, ct) = self.theta.sin_cos();
        let (sp, cp) = self.phi.sin_cos();
        [st * cp, st * sp, ct]
    }

    /// The direction of a (not necessarily unit) vector; `phi` in [0, 2 pi).
    pub fn from_vec(v: [f64; 3]) -> Self {
        let r = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let theta = (v[2] / r).clamp(-1.0, 1.0).acos();
        let mut phi = v[1].atan2(v[0]);
        if phi < 0.0 {
            phi += std::f64::consts::TAU;
        }
        Self { theta, phi }
    }
}
