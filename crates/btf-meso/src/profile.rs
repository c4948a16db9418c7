//! Planar profile curves built like a turtle path: straight lines and circular arcs joined
//! with continuous tangents (G1), evaluated by arc length.
//!
//! The curve lives in a 2D plane with coordinates (a, b); the models map it to 3D (a = y or
//! a radius, b = z). A positive turn is counter-clockwise (to the left of the heading).

/// One segment of a profile.
#[derive(Debug, Clone, Copy)]
struct Segment {
    /// Start point.
    start: [f64; 2],
    /// Heading at the start (radians, from +a towards +b).
    heading: f64,
    /// Signed curvature (0 for a line, +1/r for a left arc, -1/r for a right arc).
    curvature: f64,
    /// Arc length.
    length: f64,
}

impl Segment {
    fn point(&self, s: f64) -> [f64; 2] {
        let (t0, k) = (self.heading, self.curvature);
        if k == 0.0 {
            [self.start[0] + s * t0.cos(), self.start[1] + s * t0.sin()]
        } else {
            let t = t0 + k * s;
            [
                self.start[0] + (t.sin() - t0.sin()) / k,
                self.start[1] - (t.cos() - t0.cos()) / k,
            ]
        }
    }

    fn end_heading(&self) -> f64 {
        self.heading + self.curvature * self.length
    }
}

/// A G1 curve made of lines and arcs, parameterized by arc length.
#[derive(Debug, Clone)]
pub(crate) struct Profile {
    segments: Vec<Segment>,
    /// Cumulative arc length at the start of each segment.
    offsets: Vec<f64>,
    /// Current end point and heading.
    cursor: ([f64; 2], f64),
    total: f64,
}

impl Profile {
    /// An empty profile starting at `start` with heading `heading` (radians).
    pub(crate) fn new(start: [f64; 2], heading: f64) -> Self {
        Profile {
            segments: Vec::new(),
            offsets: Vec::new(),
            cursor: (start, heading),
            total: 0.0,
        }
    }

    fn push(&mut self, curvature: f64, length: f64) {
        if length <= 0.0 {
            return;
        }
        let seg = Segment {
            start: self.cursor.0,
            heading: self.cursor.1,
            curvature,
            length,
        };
        self.cursor = (seg.point(length), seg.end_heading());
        self.offsets.push(self.total);
        self.total += length;
        self.segments.push(seg);
    }

    /// Appends a straight line of `length`.
    pub(crate) fn line(&mut self, length: f64) -> &mut Self {
        self.push(0.0, length);
        self
    }

    /// Appends an arc of `radius` turning by `angle` radians (positive: left).
    pub(crate) fn arc(&mut self, radius: f64, angle: f64) -> &mut Self {
        self.push(angle.signum() / radius, radius * angle.abs());
        self
    }

    /// The current end point.
    pub(crate) fn end(&self) -> [f64; 2] {
        self.cursor.0
    }

    /// Total arc length.
    pub(crate) fn length(&self) -> f64 {
        self.total
    }

    /// The point at arc length `s` (clamped to [0, length]).
    pub(crate) fn point(&self, s: f64) -> [f64; 2] {
        if self.segments.is_empty() {
            return self.cursor.0;
        }
        let s = s.clamp(0.0, self.total);
        let k = self.offsets.partition_point(|&o| o <= s).saturating_sub(1);
        let seg = &self.segments[k];
        seg.point((s - self.offsets[k]).min(seg.length))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    #[test]
    fn line_and_half_circle_close_form() {
        let mut p = Profile::new([0.0, 0.0], 0.0);
        p.line(1.0).arc(0.5, PI).line(1.0);
        let e = p.end();
        assert!(
            (e[0] - 0.0).abs() < 1e-12 && (e[1] - 1.0).abs() < 1e-12,
            "{e:?}"
        );
        assert!((p.length() - (2.0 + 0.5 * PI)).abs() < 1e-12);
        // Top of the half circle, a quarter of the way round it.
        let q = p.point(1.0 + 0.25 * PI);
        assert!(
            (q[0] - 1.5).abs() < 1e-12 && (q[1] - 0.5).abs() < 1e-12,
            "{q:?}"
        );
    }

    #[test]
    fn right_turn_goes_clockwise() {
        let mut p = Profile::new([0.0, 0.0], 0.5 * PI);
        p.arc(1.0, -0.5 * PI);
        let e = p.end();
        assert!(
            (e[0] - 1.0).abs() < 1e-12 && (e[1] - 1.0).abs() < 1e-12,
            "{e:?}"
        );
    }
}
