//! The numerics against independent answers (MODEL.md section 4): mode solvers against closed
//! forms and finite elements, fractional weights and history, the steppers against the exact
//! step response (`common::oracle`), the linear and rotating Timoshenko models, and the oracle
//! itself.

mod common;

#[path = "physics/approx.rs"]
mod approx;
#[path = "physics/audit12.rs"]
mod audit12;
#[path = "physics/control.rs"]
mod control;
#[path = "physics/control_fractional.rs"]
mod control_fractional;
#[path = "physics/control_nonlinear_fractional.rs"]
mod control_nonlinear_fractional;
#[path = "physics/control_poles.rs"]
mod control_poles;
#[path = "physics/control_poles_air.rs"]
mod control_poles_air;
#[path = "physics/control_poles_approx.rs"]
mod control_poles_approx;
#[path = "physics/control_poles_timoshenko.rs"]
mod control_poles_timoshenko;
#[path = "physics/control_timoshenko.rs"]
mod control_timoshenko;
#[path = "physics/energy_balance.rs"]
mod energy_balance;
#[path = "physics/estimate.rs"]
mod estimate;
#[path = "physics/exact_method.rs"]
mod exact_method;
#[path = "physics/fidelity_estimate.rs"]
mod fidelity_estimate;
#[path = "physics/fidelity_frf.rs"]
mod fidelity_frf;
#[path = "physics/fidelity_rl.rs"]
mod fidelity_rl;
#[path = "physics/fidelity_rl_eb_loop.rs"]
mod fidelity_rl_eb_loop;
#[path = "physics/fidelity_rl_tk.rs"]
mod fidelity_rl_tk;
#[path = "physics/fidelity_sampled_frac.rs"]
mod fidelity_sampled_frac;
#[path = "physics/fit.rs"]
mod fit;
#[path = "physics/fractional.rs"]
mod fractional;
#[path = "physics/history_soe.rs"]
mod history_soe;
#[path = "physics/limits_fem.rs"]
mod limits_fem;
#[path = "physics/loop_grid.rs"]
mod loop_grid;
#[path = "physics/modes_eb.rs"]
mod modes_eb;
#[path = "physics/modes_timoshenko.rs"]
mod modes_timoshenko;
#[path = "physics/oracle.rs"]
mod oracle;
#[path = "physics/pde.rs"]
mod pde;
#[path = "physics/poles.rs"]
mod poles;
#[path = "physics/poles_stiff.rs"]
mod poles_stiff;
#[path = "physics/rotating.rs"]
mod rotating;
#[path = "physics/rotating_control.rs"]
mod rotating_control;
#[path = "physics/rotating_fractional.rs"]
mod rotating_fractional;
#[path = "physics/sensors.rs"]
mod sensors;
#[path = "physics/shaper_ei.rs"]
mod shaper_ei;
#[path = "physics/steppers.rs"]
mod steppers;
#[path = "physics/steppers_vs_oracle.rs"]
mod steppers_vs_oracle;
#[path = "physics/stream_energy.rs"]
mod stream_energy;
#[path = "physics/timoshenko_linear.rs"]
mod timoshenko_linear;
#[path = "physics/tip_cartesian.rs"]
mod tip_cartesian;
