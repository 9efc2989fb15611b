//! A closed-loop pole `s_k` of a linear time-invariant arm (MODEL.md sections 2 and 3), with its
//! damped frequency and damping ratio.

use num_complex::Complex64;

/// A closed-loop pole of the arm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pole {
    /// `s_k`, 1/s.
    pub s: Complex64,
}

impl Pole {
    /// Damped frequency `Im s / (2 pi)`, Hz.
    pub fn frequency_hz(&self) -> f64 {
        self.s.im / (2.0 * std::f64::consts::PI)
    }
    /// Damping ratio `-Re s / |s|` (1 for a pole at the origin by convention... see docs).
    pub fn damping_ratio(&self) -> f64 {
        let m = self.s.norm();
        if m == 0.0 {
            0.0
        } else {
            -self.s.re / m
        }
    }
}
