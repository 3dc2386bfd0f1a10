//! DCM controller: desired ZMP from the DCM reference and the measured DCM.
//!
//! Linear inverted pendulum (paper eq. 1, all quantities 2-D, world frame, horizontal plane):
//! ξ = x + b ẋ,  ξ̇ = (ξ − r_zmp)/b,  b = sqrt(z0/g).
//!
//! Control law (the anchor's `ZMP_d = ξ_d − ξ̇_d/ω − k(ξ_d − ξ)`, ω = 1/b):
//!
//! r_zmp_d = ξ_d − b ξ̇_d + k_dcm (ξ − ξ_d).
//!
//! Derivation of the sign: with e = ξ − ξ_d and the ZMP realised (r_zmp = r_zmp_d),
//! ė = (ξ − r_zmp_d)/b − ξ̇_d = (1 − k_dcm) e / b, so the error decays as exp(−(k_dcm − 1) t / b)
//! iff k_dcm > 1; k_dcm ≤ 1 is rejected by [`DcmController::initialise`].
//!
//! | parameter    | unit   | default | meaning                                   |
//! |--------------|--------|---------|-------------------------------------------|
//! | `com_height` | m      | table   | constant CoM height z0 of the LIP          |
//! | `gravity`    | m/s²   | g       | `parameter_table::physics::GRAVITY`        |
//! | `k_dcm`      | –      | table   | DCM feedback gain (> 1); anchor value 1.1 |
//!
//! "table": the shipped value of the parameter table `walking_parameters` (`posture.com_height`,
//! `gains.k_dcm`).

use nalgebra::Vector2;
use walking_parameters::{check_fields, gains, physics::GRAVITY, posture, Field};

use crate::error::{positive, ControlError};

/// Parameters of [`DcmController`] (see the module table for units and defaults).
#[derive(Debug, Clone, PartialEq)]
pub struct DcmControllerParameters {
    /// Constant CoM height z0 [m].
    pub com_height: f64,
    /// Gravity acceleration g [m/s²].
    pub gravity: f64,
    /// DCM feedback gain k_dcm [–], must be > 1.
    pub k_dcm: f64,
}

impl Default for DcmControllerParameters {
    fn default() -> Self {
        Self {
            com_height: posture::COM_HEIGHT.default,
            gravity: GRAVITY,
            k_dcm: gains::K_DCM.default,
        }
    }
}

impl DcmControllerParameters {
    /// The fields that are table parameters, with their entries.
    pub fn table_fields(&mut self) -> [Field<'_>; 2] {
        [
            Field::Real(&mut self.com_height, &posture::COM_HEIGHT),
            Field::Real(&mut self.k_dcm, &gains::K_DCM),
        ]
    }

    /// Validates the parameters (table ones against their entries: `gains.k_dcm` > 1, else the
    /// DCM error grows); the error names the offending one.
    pub fn validate(&self) -> Result<(), ControlError> {
        check_fields(self.clone().table_fields())?;
        positive("gravity", self.gravity)?;
        Ok(())
    }

    /// LIP time constant b = sqrt(z0/g) [s].
    pub fn time_constant(&self) -> f64 {
        (self.com_height / self.gravity).sqrt()
    }
}

/// Inputs of [`DcmController`]; all 2-D, world frame, horizontal components.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DcmControllerInputs {
    /// Measured DCM ξ = x + b ẋ [m].
    pub dcm: Vector2<f64>,
    /// Reference DCM ξ_d [m].
    pub dcm_desired: Vector2<f64>,
    /// Reference DCM velocity ξ̇_d [m/s].
    pub dcm_velocity_desired: Vector2<f64>,
}

/// DCM controller component: `initialise` / `set_inputs` / `advance` / `desired_zmp`.
#[derive(Debug, Clone)]
pub struct DcmController {
    params: DcmControllerParameters,
    b: f64,
    inputs: Option<DcmControllerInputs>,
    desired_zmp: Vector2<f64>,
}

impl DcmController {
    /// Creates the controller from validated parameters.
    pub fn initialise(params: DcmControllerParameters) -> Result<Self, ControlError> {
        params.validate()?;
        let b = params.time_constant();
        Ok(Self {
            params,
            b,
            inputs: None,
            desired_zmp: Vector2::zeros(),
        })
    }

    /// Parameters in use.
    pub fn parameters(&self) -> &DcmControllerParameters {
        &self.params
    }

    /// Changes the gain online (e.g. walking vs standing); validated like the parameter.
    pub fn set_gain(&mut self, k_dcm: f64) -> Result<(), ControlError> {
        let mut p = self.params.clone();
        p.k_dcm = k_dcm;
        p.validate()?;
        self.params = p;
        Ok(())
    }

    /// Sets the inputs of the next `advance`; rejects non-finite values.
    pub fn set_inputs(&mut self, inputs: &DcmControllerInputs) -> Result<(), ControlError> {
        let finite = |v: &Vector2<f64>| v.iter().all(|x| x.is_finite());
        if !finite(&inputs.dcm) {
            return Err(ControlError::NonFiniteInput("dcm"));
        }
        if !finite(&inputs.dcm_desired) {
            return Err(ControlError::NonFiniteInput("dcm_desired"));
        }
        if !finite(&inputs.dcm_velocity_desired) {
            return Err(ControlError::NonFiniteInput("dcm_velocity_desired"));
        }
        self.inputs = Some(*inputs);
        Ok(())
    }

    /// Computes r_zmp_d = ξ_d − b ξ̇_d + k_dcm (ξ − ξ_d).
    pub fn advance(&mut self) -> Result<(), ControlError> {
        let i = self
            .inputs
            .as_ref()
            .ok_or(ControlError::InputNotSet("DcmControllerInputs"))?;
        self.desired_zmp = i.dcm_desired - self.b * i.dcm_velocity_desired
            + self.params.k_dcm * (i.dcm - i.dcm_desired);
        Ok(())
    }

    /// Desired ZMP r_zmp_d [m], world frame, horizontal plane.
    pub fn desired_zmp(&self) -> Vector2<f64> {
        self.desired_zmp
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_gain_not_above_one() {
        let p = DcmControllerParameters {
            k_dcm: 1.0,
            ..Default::default()
        };
        let e = DcmController::initialise(p).unwrap_err();
        assert!(e.to_string().contains("k_dcm"), "{e}");
        let p = DcmControllerParameters {
            com_height: -0.1,
            ..Default::default()
        };
        assert!(DcmController::initialise(p)
            .unwrap_err()
            .to_string()
            .contains("com_height"));
    }

    #[test]
    fn advance_before_inputs_is_an_error() {
        let mut c = DcmController::initialise(Default::default()).unwrap();
        assert_eq!(
            c.advance(),
            Err(ControlError::InputNotSet("DcmControllerInputs"))
        );
        let bad = DcmControllerInputs {
            dcm: Vector2::new(f64::NAN, 0.0),
            ..Default::default()
        };
        assert_eq!(c.set_inputs(&bad), Err(ControlError::NonFiniteInput("dcm")));
    }

    /// LIP with the ZMP realised as commanded: the DCM error decays as exp(−(k−1)t/b)
    /// (checked against the analytic rate) for a constant and for a moving reference.
    #[test]
    fn reduces_dcm_error_on_lip() {
        let params = DcmControllerParameters {
            k_dcm: 2.0,
            ..Default::default()
        };
        let b = params.time_constant();
        let mut c = DcmController::initialise(params.clone()).unwrap();
        let dt = 1e-4;
        // Reference: DCM of a LIP whose ZMP moves at constant velocity v (ξ_d = r + b v).
        let v = Vector2::new(0.1, -0.05);
        let e0 = Vector2::new(0.03, -0.02);
        let mut xi = b * v + e0; // r_ref(0) = 0
        let t_end = 1.0;
        let steps = (t_end / dt) as usize;
        for k in 0..steps {
            let t = k as f64 * dt;
            let xi_d = v * t + b * v;
            c.set_inputs(&DcmControllerInputs {
                dcm: xi,
                dcm_desired: xi_d,
                dcm_velocity_desired: v,
            })
            .unwrap();
            c.advance().unwrap();
            let r = c.desired_zmp();
            // Exact step of ξ̇ = (ξ − r)/b with r held over dt.
            let a = (dt / b).exp();
            xi = r + (xi - r) * a;
        }
        let e = xi - (v * t_end + b * v);
        let expected = e0 * (-(params.k_dcm - 1.0) * t_end / b).exp();
        assert!(
            (e - expected).norm() < 1e-3 * e0.norm(),
            "e {e:?} expected {expected:?}"
        );
        assert!(e.norm() < 0.05 * e0.norm());
    }
}
