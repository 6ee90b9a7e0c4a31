//! Fixed-step integration. The right-hand side is passed in, so one stepper serves every system.

/// A state that an explicit Runge–Kutta scheme can advance: x + h·ẋ.
pub trait OdeState: Copy {
    /// Returns `self + h * rate`.
    fn add_scaled(&self, rate: &Self, h: f64) -> Self;

    /// Returns `self + h/6 (k1 + 2 k2 + 2 k3 + k4)`, the last line of RK4; override to do it in one pass.
    #[inline]
    fn rk4_combine(&self, k: [&Self; 4], h: f64) -> Self {
        let sixth = h / 6.0;
        self.add_scaled(k[0], sixth).add_scaled(k[1], 2.0 * sixth).add_scaled(k[2], 2.0 * sixth).add_scaled(k[3], sixth)
    }
}

impl OdeState for f64 {
    fn add_scaled(&self, rate: &Self, h: f64) -> Self {
        self + h * rate
    }
}

impl<const N: usize> OdeState for [f64; N] {
    fn add_scaled(&self, rate: &Self, h: f64) -> Self {
        std::array::from_fn(|i| self[i] + h * rate[i])
    }
}

/// One step of the classical fourth-order Runge–Kutta scheme from `t` to `t + h`.
///
/// `f(t, x)` is evaluated at the stage times t, t + h/2 (twice) and t + h, so time-varying inputs such as
/// disturbances enter at the stage times. Global error is O(h⁴).
#[must_use]
#[inline]
pub fn rk4<S: OdeState>(t: f64, h: f64, x: &S, mut f: impl FnMut(f64, &S) -> S) -> S {
    let k1 = f(t, x);
    rk4_from(t, h, x, &k1, f)
}

/// [`rk4`] with the first stage `k1 = f(t, x)` already evaluated by the caller, who needed it anyway.
#[must_use]
#[inline(always)]
pub fn rk4_from<S: OdeState>(t: f64, h: f64, x: &S, k1: &S, mut f: impl FnMut(f64, &S) -> S) -> S {
    let half = 0.5 * h;
    let k1 = *k1;
    let k2 = f(t + half, &x.add_scaled(&k1, half));
    let k3 = f(t + half, &x.add_scaled(&k2, half));
    let k4 = f(t + h, &x.add_scaled(&k3, h));
    x.rk4_combine([&k1, &k2, &k3, &k4], h)
}
