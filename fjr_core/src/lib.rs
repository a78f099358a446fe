//! # fjr_core — the math of fjr
//!
//! The 2-link flexible joint robot (Spong model) and the *unified vibration suppression and
//! compliance controller* of Cui, Sun, Liu & Liu, "Unified Vibration Suppression and Compliance
//! Control for Flexible Joint Robot" (Trans. Nanjing Univ. Aero. Astro., 2021), equations cited by
//! number. Pure Rust: no transport, async, wall clock or logging. Both ROS 2 nodes and the offline
//! simulator are thin layers over this crate.
//!
//! ## Notation (paper → code)
//! | paper | code | meaning |
//! |---|---|---|
//! | q, q̇ | `q`, `dq` | link positions and velocities \[rad, rad/s\] |
//! | θ, θ̇ | `theta`, `dtheta` | motor positions and velocities (link units) |
//! | M(q), C(q,q̇)q̇, g(q) | [`model::FjrParams::inertia`], `coriolis`, `gravity_torque` | Eq.(59) |
//! | K, B, D_q, D_θ | `stiffness`, `motor_inertia`, `link_damping`, `motor_damping` | Table 1 |
//! | f_e, τ_e = Jᵀf_e | `f_e`, [`model::FjrParams::external_torque`] | tip force, Eq.(1) |
//! | Y_q(q), p_q | [`model::gravity_regressor`], `p_q` | Eq.(3) |
//! | β(f_e), ω(f_e) | `beta`, `omega` | force region and weight, Eqs.(6)–(7) |
//! | e_q = q − q_d | `e_q` | link error |
//! | s | `s` | vibration suppression term, Eq.(11) |
//! | θ_d | `theta_d` | desired motor input, Eq.(9) |
//! | θ̂_d, φ, e_o = θ_d − θ̂_d | `theta_hat_d`, `phi`, `e_o` | adaptive observer, Eq.(20) |
//! | B̂_o, D̂_θo | `p_theta_o` | observer estimates, Eq.(21) |
//! | ê_θ, θ̂̇_r, ê_sθ | `e_theta_hat`, `dtheta_r`, `e_s` | Eqs.(22)–(23) |
//! | p̂_θ = (B̂, D̂_θ) | `p_theta` | motor-side estimates, Eqs.(24)–(25) |
//! | K_p, K_d, γ, α₁₂₃, ρ, λ_o, λ_θ, K_o (K_e), K_θ, Γ | [`controller::UnifiedGains`] | Eq.(61) |
//!
//! ## Layout
//! - [`model`]: the physics; [`integrator`]: RK4; [`plant`]: the simulated robot; [`force`]: Eq.(63).
//! - [`controller`]: the unified law (its terms evaluated by `&self`, its states advanced by
//!   `&mut self`) and the baselines; [`gains`]: Eqs.(46), (47), (57).
//! - [`params`]: ROS 2 parameters, params files and typed access (enums spelled once,
//!   `declare_params!`); [`config`]: each node's one declaration, from which come its spec table,
//!   its typed parameters and its settings ([`config::PlantSettings`], [`config::ControllerSettings`]).
//! - [`columns`]: the offline simulator's CSV columns (the CLI's CSV and the Python arrays).
//! - [`sim`]: the offline closed loop; [`metrics`]: what a run is judged by; [`passivity`]: the
//!   paper's passivity inequality, Eq.(50), evaluated on a run.
#![warn(missing_docs)]

pub mod columns;
pub mod config;
pub mod controller;
pub mod decimation;
pub mod force;
pub mod gains;
pub mod integrator;
pub mod metrics;
pub mod model;
pub mod params;
pub mod passivity;
pub mod plant;
pub mod sim;
pub mod window;

pub use nalgebra;
