//! The `modes.count` convergence note of a run (`summary.json` `highest_mode_share`, issue 17
//! item 5): how much of the tip deflection the highest mode kept carries.
//!
//! For the linear models the tip deflection is linear in the modal coordinates,
//! `w(L,t) - L theta(t) = sum_i c_i q_i(t)` with `c_i = Phi_i(L) - L Phi_i'(0)` (eb-fractional,
//! MODEL.md section 2; `Psi_i(0)` for timoshenko-kv, section 3), so the highest mode's part of
//! it is `c_N q_N(t)`, and
//! ```text
//! highest_mode_share = max_t |c_N q_N(t)| / max_t |w(L,t) - L theta(t)|
//! ```
//! over the kept samples. A share well below the accuracy wanted says the modes above `N` would
//! change little *of what the kept modes represent*; it is a note, not an error bound: the
//! truncation error against the beam PDE (README "How the numbers are checked",
//! `tests/physics/pde.rs`) falls like `N^-1` for an arm without hub inertia, where the share
//! falls like `N^-2` or faster. Two running maxima ([`ModeShare::observe`], `O(1)` a sample,
//! `O(N_samples)` a run), so it can be taken on a streamed series. `None` (`null`) where the run
//! has no flexible mode, a tip deflection that stays 0, or is the rotating-frame model (whose
//! deflection is not linear in its frame coordinates).

use crate::arm::{Arm, Output, Series};

/// The running maxima of `|c_N q_N|` and of the tip deflection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeShare {
    /// The highest coordinate's index `N`.
    index: usize,
    /// `c_N = Phi_N(L) - L Phi_N'(0)`, m per unit `q_N`.
    coefficient: f64,
    peak_mode: f64,
    peak_deflection: f64,
}

impl ModeShare {
    /// The accumulator for `arm` (`None` where there is no share: module docs).
    pub fn of(arm: &Arm) -> Option<ModeShare> {
        let (n, coefficient) = match arm {
            Arm::EbFractional(m) => {
                let n = m.mode_count();
                (
                    n,
                    unit_part(n, |q| m.tip_position(q) - m.length * m.hub_angle(q)),
                )
            }
            Arm::TimoshenkoKv(m) => {
                let n = m.mode_count();
                (
                    n,
                    unit_part(n, |q| m.tip_position(q) - m.length * m.hub_angle(q)),
                )
            }
            Arm::Rotating(_) => return None,
        };
        // the rigid mode alone (count 0) has no flexible mode to report
        (n >= 2).then_some(ModeShare {
            index: n - 1,
            coefficient: coefficient?,
            peak_mode: 0.0,
            peak_deflection: 0.0,
        })
    }

    /// Take one sample: the modal coordinates `q` and the tip deflection.
    pub fn observe(&mut self, q: &[f64], tip_deflection: f64) {
        if let Some(&qn) = q.get(self.index) {
            self.peak_mode = self.peak_mode.max((self.coefficient * qn).abs());
        }
        self.peak_deflection = self.peak_deflection.max(tip_deflection.abs());
    }

    /// The share so far (`None` while the tip deflection has been 0).
    pub fn share(&self) -> Option<f64> {
        (self.peak_deflection > 0.0).then(|| self.peak_mode / self.peak_deflection)
    }
}

/// `c_N`: the tip deflection of the unit vector `e_N` (`n` coordinates).
fn unit_part(n: usize, deflection: impl Fn(&[f64]) -> f64) -> Option<f64> {
    let mut e = vec![0.0; n];
    *e.last_mut()? = 1.0;
    Some(deflection(&e))
}

/// [`ModeShare`] over the kept samples of `series`, the run of `arm`.
pub fn highest_mode_share(arm: &Arm, series: &Series) -> Option<f64> {
    let mut share = ModeShare::of(arm)?;
    for (q, &w) in series
        .modal
        .q
        .iter()
        .zip(series.output(Output::TipDeflection))
    {
        share.observe(q, w);
    }
    share.share()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The running maxima: `|c_N q_N|` and `|deflection|` at different samples, each of its own
    /// peak; a coordinate vector shorter than `N + 1` leaves the mode's maximum alone.
    #[test]
    fn the_share_is_the_ratio_of_the_two_running_maxima() {
        let mut m = ModeShare {
            index: 2,
            coefficient: -0.5,
            peak_mode: 0.0,
            peak_deflection: 0.0,
        };
        assert_eq!(m.share(), None);
        m.observe(&[1.0, 2.0, 0.02], -0.4);
        m.observe(&[1.0, 2.0, -0.06], 0.1);
        m.observe(&[1.0], 0.2);
        assert_eq!(m.share(), Some(0.5 * 0.06 / 0.4));
    }
}
