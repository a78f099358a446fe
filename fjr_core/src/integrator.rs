//! Fixed-step classical Runge–Kutta (RK4) integration.

/// A state an explicit Runge–Kutta method can combine: `x + h·ẋ`.
pub trait OdeState: Copy {
    /// Returns `self + h·d`.
    fn add_scaled(&self, d: &Self, h: f64) -> Self;
}

/// One classical RK4 step of ẋ = f(t, x) from `t` to `t + h`.
pub fn rk4_step<S: OdeState>(f: &mut impl FnMut(f64, &S) -> S, t: f64, x: &S, h: f64) -> S {
    let k1 = f(t, x);
    let k2 = f(t + 0.5 * h, &x.add_scaled(&k1, 0.5 * h));
    let k3 = f(t + 0.5 * h, &x.add_scaled(&k2, 0.5 * h));
    let k4 = f(t + h, &x.add_scaled(&k3, h));
    x.add_scaled(&k1, h / 6.0)
        .add_scaled(&k2, h / 3.0)
        .add_scaled(&k3, h / 3.0)
        .add_scaled(&k4, h / 6.0)
}

/// Integrates from `t0` over `span` in `n` equal RK4 steps.
pub fn rk4_integrate<S: OdeState>(
    f: &mut impl FnMut(f64, &S) -> S,
    t0: f64,
    x0: &S,
    span: f64,
    n: usize,
) -> S {
    let h = span / n as f64;
    let mut x = *x0;
    for i in 0..n {
        x = rk4_step(f, t0 + i as f64 * h, &x, h);
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Copy)]
    struct Osc([f64; 2]);
    impl OdeState for Osc {
        fn add_scaled(&self, d: &Self, h: f64) -> Self {
            Osc([self.0[0] + h * d.0[0], self.0[1] + h * d.0[1]])
        }
    }

    /// Damped, forced oscillator ẍ + 2ζω ẋ + ω² x = cos t, whose solution is known in closed form.
    fn error_with_steps(n: usize) -> f64 {
        let (w, z) = (3.0_f64, 0.1_f64);
        let mut f =
            |t: f64, x: &Osc| Osc([x.0[1], t.cos() - 2.0 * z * w * x.0[1] - w * w * x.0[0]]);
        // Particular solution A cos t + B sin t.
        let den = (w * w - 1.0).powi(2) + (2.0 * z * w).powi(2);
        let (a, b) = ((w * w - 1.0) / den, 2.0 * z * w / den);
        // Start on the particular solution so the exact answer stays A cos t + B sin t.
        let x0 = Osc([a, b]);
        let t1 = 5.0;
        let x = rk4_integrate(&mut f, 0.0, &x0, t1, n);
        let exact = a * t1.cos() + b * t1.sin();
        (x.0[0] - exact).abs()
    }

    #[test]
    fn rk4_converges_with_fourth_order() {
        let e1 = error_with_steps(100);
        let e2 = error_with_steps(200);
        let e3 = error_with_steps(400);
        let order1 = (e1 / e2).log2();
        let order2 = (e2 / e3).log2();
        assert!(
            (3.8..4.3).contains(&order1),
            "observed order {order1} (errors {e1:e}, {e2:e})"
        );
        assert!(
            (3.8..4.3).contains(&order2),
            "observed order {order2} (errors {e2:e}, {e3:e})"
        );
    }

    #[test]
    fn rk4_is_exact_for_cubic_polynomials() {
        // ẋ = 3t² ⇒ x = t³; RK4 (Simpson's rule for pure quadrature) integrates it exactly.
        #[derive(Clone, Copy)]
        struct S(f64);
        impl OdeState for S {
            fn add_scaled(&self, d: &Self, h: f64) -> Self {
                S(self.0 + h * d.0)
            }
        }
        let x = rk4_integrate(&mut |t: f64, _: &S| S(3.0 * t * t), 0.0, &S(0.0), 2.0, 3);
        assert!((x.0 - 8.0).abs() < 1e-12);
    }
}
