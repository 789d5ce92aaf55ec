use crate::ModelError;

/// Physical parameters of a quarter car, before validation.
///
/// Build a [`QuarterCar`] with [`QuarterCarParams::build`], which checks every field.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuarterCarParams {
    /// Sprung (body) mass M_s in kg. By default, 250 kg (the study's).
    pub ms: f64,
    /// Unsprung (wheel) mass M_u in kg. By default, 25 kg (the study's).
    pub mu: f64,
    /// Tyre stiffness k_u in N/m. By default, 1e5 N/m (the study's).
    pub kt: f64,
    /// Suspension stiffness k_s in N/m. By default, 1e4 N/m (the centre study point).
    pub ks: f64,
    /// Suspension damping c_s in N·s/m. By default, 1e3 N·s/m (the centre study point).
    pub cs: f64,
}

impl Default for QuarterCarParams {
    fn default() -> Self {
        Self { ms: 250.0, mu: 25.0, kt: 1e5, ks: 1e4, cs: 1e3 }
    }
}

impl QuarterCarParams {
    /// Validates every field and returns the model.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] naming the first field that is non-finite, zero
    /// or negative.
    pub fn build(self) -> Result<QuarterCar, ModelError> {
        check("ms", self.ms, "kg")?;
        check("mu", self.mu, "kg")?;
        check("kt", self.kt, "N/m")?;
        check("ks", self.ks, "N/m")?;
        check("cs", self.cs, "N·s/m")?;
        Ok(QuarterCar { p: self })
    }
}

fn check(field: &'static str, value: f64, unit: &'static str) -> Result<(), ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(ModelError::InvalidParameter { field, value, unit })
    }
}

/// A validated quarter car: every parameter is finite and strictly positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QuarterCar {
    p: QuarterCarParams,
}

impl QuarterCar {
    /// The study's masses and tyre with the given suspension stiffness and damping.
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] if `ks` or `cs` is not finite and positive.
    pub fn new(ks: f64, cs: f64) -> Result<Self, ModelError> {
        QuarterCarParams { ks, cs, ..QuarterCarParams::default() }.build()
    }

    /// The same car with another damping coefficient (a semi-active damper's floor or
    /// ceiling, say).
    ///
    /// # Errors
    /// [`ModelError::InvalidParameter`] if `cs` is not finite and positive.
    pub fn with_cs(&self, cs: f64) -> Result<Self, ModelError> {
        QuarterCarParams { cs, ..self.p }.build()
    }

    /// The validated parameters.
    pub fn params(&self) -> QuarterCarParams {
        self.p
    }
    /// Sprung mass in kg.
    pub fn ms(&self) -> f64 {
        self.p.ms
    }
    /// Unsprung mass in kg.
    pub fn mu(&self) -> f64 {
        self.p.mu
    }
    /// Tyre stiffness in N/m.
    pub fn kt(&self) -> f64 {
        self.p.kt
    }
    /// Suspension stiffness in N/m.
    pub fn ks(&self) -> f64 {
        self.p.ks
    }
    /// Suspension damping in N·s/m.
    pub fn cs(&self) -> f64 {
        self.p.cs
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_each_bad_field_by_name() {
        for (field, bad) in [("ms", 0.0), ("mu", -1.0), ("kt", f64::NAN), ("ks", -5.0)] {
            let mut p = QuarterCarParams::default();
            match field {
                "ms" => p.ms = bad,
                "mu" => p.mu = bad,
                "kt" => p.kt = bad,
                _ => p.ks = bad,
            }
            let err = p.build().unwrap_err();
            let ModelError::InvalidParameter { field: f, .. } = err else { panic!("{err}") };
            assert_eq!(f, field);
            assert!(err.to_string().contains(&format!("`{field}`")));
        }
        let err = QuarterCar::new(1e3, f64::INFINITY).unwrap_err();
        assert!(err.to_string().contains("`cs` = inf"), "{err}");
    }
}
