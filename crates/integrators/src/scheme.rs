use faer::Mat;
use ridemap_model::QuarterCar;

/// A time-stepping scheme.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Scheme {
    /// Forward (explicit) Euler, first order, as in the study.
    Euler,
    /// Classical fourth-order Runge–Kutta with the road held over the step.
    Rk4,
}

impl Scheme {
    /// Name used on the command line and in output.
    pub fn name(self) -> &'static str {
        match self {
            Scheme::Euler => "euler",
            Scheme::Rk4 => "rk4",
        }
    }

    /// Order of accuracy for smooth right-hand sides.
    pub fn order(self) -> u32 {
        match self {
            Scheme::Euler => 1,
            Scheme::Rk4 => 4,
        }
    }

    /// The homogeneous one-step map `Φ = Σ_{k≤p} (dt A)^k / k!` of `x' = A x` (any square
    /// `A`: a closed loop's), `p` the scheme's order.
    pub fn step_matrix_of(self, a: &Mat<f64>, dt: f64) -> Mat<f64> {
        let n = a.nrows();
        let ha = Mat::from_fn(n, n, |i, j| dt * a[(i, j)]);
        let mut phi = Mat::<f64>::identity(n, n);
        let mut term = Mat::<f64>::identity(n, n);
        let mut fact = 1.0;
        for k in 1..=self.order() as usize {
            term = &term * &ha;
            fact *= k as f64;
            phi += &term * (1.0 / fact);
        }
        phi
    }

    /// The one-step map of the passive car, `x_{n+1} = Φ x_n + Γ z_n`.
    pub fn step_matrices(self, car: &QuarterCar, dt: f64) -> (Mat<f64>, [f64; 4]) {
        let ss = car.state_space();
        let ha = Mat::from_fn(4, 4, |i, j| dt * ss.a[(i, j)]);
        let id = Mat::<f64>::identity(4, 4);
        // Φ = Σ_{k≤p} (hA)^k / k!, Γ = h Σ_{k<p} (hA)^k / (k+1)! B, p = 1 (Euler) or 4 (RK4).
        let p = self.order() as usize;
        let mut phi = id.clone();
        let mut g = id.clone();
        let mut term = id;
        let mut fact = 1.0;
        for k in 1..=p {
            term = &term * &ha;
            fact *= k as f64;
            phi += &term * (1.0 / fact);
            if k < p {
                g += &term * (1.0 / (fact * (k + 1) as f64));
            }
        }
        let gamma = std::array::from_fn(|i| dt * (0..4).map(|j| g[(i, j)] * ss.b[j]).sum::<f64>());
        (phi, gamma)
    }
}

impl std::str::FromStr for Scheme {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "euler" => Ok(Scheme::Euler),
            "rk4" => Ok(Scheme::Rk4),
            _ => Err(format!("unknown integrator `{s}`: expected euler or rk4")),
        }
    }
}

impl std::fmt::Display for Scheme {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
