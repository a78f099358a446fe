//! The simulated plant: the true FJR model, RK4 with substeps, optional joint limits.

use crate::integrator::rk4_step;
use crate::model::{Dynamics, FjrParams, FjrState, Trig};
use nalgebra::Vector2;

/// Soft joint limits: a stiff unilateral spring-damper beyond \[lower, upper\] (an end stop).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Lower limits \[rad\].
    pub lower: Vector2<f64>,
    /// Upper limits \[rad\].
    pub upper: Vector2<f64>,
    /// End-stop stiffness \[N·m/rad\].
    pub stiffness: f64,
    /// End-stop damping \[N·m·s/rad\], acting only while in contact.
    pub damping: f64,
}

impl JointLimits {
    /// Torque the end stops apply at link state (q, q̇); never pulls a link towards a stop.
    pub fn torque(&self, q: &Vector2<f64>, dq: &Vector2<f64>) -> Vector2<f64> {
        let mut t = Vector2::zeros();
        for i in 0..2 {
            if q[i] > self.upper[i] {
                t[i] = (-self.stiffness * (q[i] - self.upper[i]) - self.damping * dq[i]).min(0.0);
            } else if q[i] < self.lower[i] {
                t[i] = (self.stiffness * (self.lower[i] - q[i]) - self.damping * dq[i]).max(0.0);
            }
        }
        t
    }
}

/// Plant configuration: the true model and the integration settings.
#[derive(Debug, Clone, PartialEq)]
pub struct PlantConfig {
    /// The true physical parameters (independent of what the controller believes).
    pub model: FjrParams,
    /// RK4 substeps per control period (≥ 1).
    pub substeps: usize,
    /// Initial state.
    pub initial: FjrState,
    /// Optional end stops.
    pub joint_limits: Option<JointLimits>,
}

/// The plant: integrates Eqs.(1)–(2) under a zero-order-hold motor torque.
#[derive(Debug, Clone)]
pub struct Plant {
    cfg: PlantConfig,
    /// `cfg.model.dynamics()`, computed once for every RK4 stage.
    dynamics: Dynamics,
    state: FjrState,
}

impl Plant {
    /// A plant at its configured initial state.
    pub fn new(cfg: PlantConfig) -> Self {
        let state = cfg.initial;
        let dynamics = cfg.model.dynamics();
        Self {
            cfg,
            dynamics,
            state,
        }
    }

    /// Current state.
    pub fn state(&self) -> &FjrState {
        &self.state
    }

    /// The configuration.
    pub fn config(&self) -> &PlantConfig {
        &self.cfg
    }

    /// Resets to the configured initial state.
    pub fn reset(&mut self) {
        self.state = self.cfg.initial;
    }

    /// State derivative with motor torque `tau` and tip force `f_e` (τ_e = Jᵀ f_e, Eq.(1)).
    pub fn derivative(&self, x: &FjrState, tau: &Vector2<f64>, f_e: &Vector2<f64>) -> FjrState {
        let m = &self.cfg.model;
        let t = Trig::new(&x.q);
        // τ_e = Jᵀ(q) f_e, as FjrParams::external_torque, from the same sines and cosines.
        let mut tau_ext = m.jacobian_at(&t).transpose() * f_e;
        if let Some(lim) = &self.cfg.joint_limits {
            tau_ext += lim.torque(&x.q, &x.dq);
        }
        self.dynamics.derivative_at(&t, x, tau, &tau_ext)
    }

    /// Advances one control period `dt` from time `t` with `tau` held constant and the tip force
    /// given as a function of time (evaluated at every RK4 stage, so force ramps are resolved).
    pub fn step(
        &mut self,
        t: f64,
        dt: f64,
        tau: &Vector2<f64>,
        f_e: &impl Fn(f64) -> Vector2<f64>,
    ) {
        let n = self.cfg.substeps.max(1);
        let h = dt / n as f64;
        let mut f = |ts: f64, x: &FjrState| self.derivative(x, tau, &f_e(ts));
        let mut x = self.state;
        for i in 0..n {
            x = rk4_step(&mut f, t + i as f64 * h, &x, h);
        }
        self.state = x;
    }

    /// A motor brake: holds the rotors at `theta` at rest (θ̇ = 0), the links stay free.
    pub fn hold_motors(&mut self, theta: Vector2<f64>) {
        self.state.theta = theta;
        self.state.dtheta = Vector2::zeros();
    }

    /// Spring torque K(θ − q), what joint torque sensors report.
    pub fn spring_torque(&self) -> Vector2<f64> {
        self.cfg
            .model
            .spring_torque(&self.state.q, &self.state.theta)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> PlantConfig {
        let model = FjrParams::paper();
        let q = Vector2::zeros();
        PlantConfig {
            model,
            substeps: 4,
            initial: FjrState {
                q,
                dq: q,
                theta: model.equilibrium_motor_position(&q),
                dtheta: q,
            },
            joint_limits: None,
        }
    }

    #[test]
    fn held_equilibrium_stays_put() {
        let mut p = Plant::new(cfg());
        let tau = p.spring_torque();
        for k in 0..1000 {
            p.step(k as f64 * 1e-3, 1e-3, &tau, &|_| Vector2::zeros());
        }
        assert!((p.state().q).norm() < 1e-9, "{:?}", p.state());
    }

    #[test]
    fn unpowered_arm_falls_and_conserves_nothing_extra() {
        // With zero motor torque the arm sags under gravity: q₁ must decrease.
        let mut p = Plant::new(cfg());
        for k in 0..200 {
            p.step(k as f64 * 1e-3, 1e-3, &Vector2::zeros(), &|_| {
                Vector2::zeros()
            });
        }
        assert!(p.state().q.x < -1e-3);
    }

    /// The plant computes the sines and cosines of a state once for J(q), M(q), C and g(q); the
    /// result must be the bits of the separate functions (τ_e = Jᵀf_e, then Eqs.(1)–(2)).
    #[test]
    fn shared_trigonometry_gives_the_separate_functions_bits() {
        let p = Plant::new(cfg());
        let m = FjrParams::paper();
        for k in 0..200 {
            let a = k as f64 * 0.37;
            let x = FjrState {
                q: Vector2::new(a.sin() * 3.0, (1.3 * a).cos() * 2.5),
                dq: Vector2::new(a.cos() * 4.0, -a),
                theta: Vector2::new(a * 0.1, -a.sin()),
                dtheta: Vector2::new(1.0 - a, a * 0.5),
            };
            let tau = Vector2::new(a - 3.0, 2.0 * a.cos());
            let f = Vector2::new(1.5 * a.sin(), -2.0);
            let separate = m.derivative(&x, &tau, &m.external_torque(&x.q, &f));
            let shared = p.derivative(&x, &tau, &f);
            assert_eq!(format!("{shared:?}"), format!("{separate:?}"));
        }
    }

    #[test]
    fn end_stop_pushes_back() {
        let lim = JointLimits {
            lower: Vector2::new(-1.0, -1.0),
            upper: Vector2::new(1.0, 1.0),
            stiffness: 1e3,
            damping: 10.0,
        };
        let t = lim.torque(&Vector2::new(1.1, -1.2), &Vector2::new(0.5, 0.0));
        assert!(t.x < 0.0 && t.y > 0.0);
        // Moving out of contact quickly: the damper must not pull the link into the stop.
        let t = lim.torque(&Vector2::new(1.01, 0.0), &Vector2::new(-50.0, 0.0));
        assert_eq!(t.x, 0.0);
        assert_eq!(
            lim.torque(&Vector2::new(0.5, 0.0), &Vector2::new(3.0, 0.0)),
            Vector2::zeros()
        );
    }

    #[test]
    fn substeps_converge() {
        // The same 0.5 s free fall with 1, 2 and 8 substeps: refining the step changes the answer less
        // and less (RK4 is 4th order, so 8 substeps is the reference).
        let run = |n| {
            let mut c = cfg();
            c.substeps = n;
            let mut p = Plant::new(c);
            for k in 0..500 {
                p.step(k as f64 * 1e-3, 1e-3, &Vector2::new(5.0, -2.0), &|t| {
                    Vector2::new(t, -t)
                });
            }
            *p.state()
        };
        let (a, b, r) = (run(1), run(2), run(8));
        let ea = (a.q - r.q).norm() + (a.theta - r.theta).norm();
        let eb = (b.q - r.q).norm() + (b.theta - r.theta).norm();
        assert!(eb < ea / 8.0, "{ea:e} {eb:e}");
    }
}
