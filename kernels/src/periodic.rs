//! The fully periodic box: minimum-image separations and wrapping into [0, L).

/// A periodic box with edges `length` = [Lx, Ly, Lz] in metres, origin at 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicBox {
    /// Edge lengths [m].
    pub length: [f64; 3],
    /// Half edge lengths [m], kept to avoid a multiply per pair.
    pub half: [f64; 3],
}

impl PeriodicBox {
    /// A box with the given edge lengths (each must be positive and finite; the scene checks).
    #[must_use]
    pub fn new(length: [f64; 3]) -> Self {
        Self { length, half: [0.5 * length[0], 0.5 * length[1], 0.5 * length[2]] }
    }

    /// Volume [m^3].
    #[must_use]
    pub fn volume(&self) -> f64 {
        self.length[0] * self.length[1] * self.length[2]
    }

    /// Minimum-image component of a separation `d = x_j - x_i` with |d| <= L.
    ///
    /// Exactly antisymmetric: `minimum_image(-d) == -minimum_image(d)` bit for bit,
    /// because the two branches mirror each other and IEEE negation is exact. That is
    /// what makes pair forces equal and opposite to the last bit across the seam.
    #[inline(always)]
    #[must_use]
    pub fn minimum_image(d: f64, length: f64, half: f64) -> f64 {
        // Written as selects, not branches, so the loops that call it vectorise.
        let down = if d > half { length } else { 0.0 };
        let up = if d < -half { length } else { 0.0 };
        (d - down) + up
    }

    /// Wraps a coordinate that has left [0, L) by less than one box length.
    ///
    /// A coordinate a hair below 0 can round to exactly L when L is added; such a
    /// coordinate is the same point as 0, and cell indexing clamps it, so it is kept.
    #[inline(always)]
    #[must_use]
    pub fn wrap(x: f64, length: f64) -> f64 {
        let down = if x >= length { length } else { 0.0 };
        let up = if x < 0.0 { length } else { 0.0 };
        (x - down) + up
    }
}

#[cfg(test)]
mod tests {
    use super::PeriodicBox;

    #[test]
    fn minimum_image_is_antisymmetric_and_short() {
        let (l, h) = (1.0, 0.5);
        for &d in &[0.0, 0.3, 0.5, 0.5000001, 0.9, 1.0, -0.2, -0.5, -0.7, -1.0, 1e-300] {
            let m = PeriodicBox::minimum_image(d, l, h);
            assert_eq!(PeriodicBox::minimum_image(-d, l, h), -m);
            assert!(m.abs() <= h, "{d} -> {m}");
        }
    }

    #[test]
    fn wrap_lands_in_the_box() {
        for &x in &[-0.25, -1e-20, 0.0, 0.5, 1.0, 1.75] {
            let w = PeriodicBox::wrap(x, 1.0);
            assert!((0.0..=1.0).contains(&w), "{x} -> {w}");
        }
        assert_eq!(PeriodicBox::wrap(1.25, 1.0), 0.25);
        assert_eq!(PeriodicBox::wrap(-0.25, 1.0), 0.75);
    }
}
