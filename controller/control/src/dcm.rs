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
//! iff k_dcm > 1; k_dcm ≤ 1 is rejected by [`Advanceable::initialise`].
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
use walking_component::Advanceable;
use walking_parameters::{check_fields, gains, physics::GRAVITY, posture, Field};

use crate::error::{finite_input, positive, ControlError};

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
    pub p_W_dcm: Vector2<f64>,
    /// Reference DCM ξ_d [m].
    pub p_W_dcm_desired: Vector2<f64>,
    /// Reference DCM velocity ξ̇_d [m/s].
    pub v_W_dcm_desired: Vector2<f64>,
}

/// Output of [`DcmController`]: world frame, horizontal plane.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DcmControllerOutput {
    /// Desired ZMP r_zmp_d [m].
    pub p_W_zmp_desired: Vector2<f64>,
}

/// DCM controller component ([`Advanceable`]).
#[derive(Debug, Clone)]
pub struct DcmController {
    params: DcmControllerParameters,
    b: f64,
    input: Option<DcmControllerInputs>,
    output: DcmControllerOutput,
}

impl DcmController {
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
}

impl Advanceable for DcmController {
    type Parameters = DcmControllerParameters;
    type Input = DcmControllerInputs;
    type Output = DcmControllerOutput;
    type Error = ControlError;

    /// Creates the controller from validated parameters.
    fn initialise(params: DcmControllerParameters) -> Result<Self, ControlError> {
        params.validate()?;
        let b = params.time_constant();
        Ok(Self {
            params,
            b,
            input: None,
            output: DcmControllerOutput::default(),
        })
    }

    fn input_mut(&mut self) -> &mut DcmControllerInputs {
        self.input.get_or_insert_with(Default::default)
    }

    /// Rejects non-finite inputs, then computes r_zmp_d = ξ_d − b ξ̇_d + k_dcm (ξ − ξ_d).
    fn advance(&mut self) -> Result<(), ControlError> {
        let i = self
            .input
            .as_ref()
            .ok_or(ControlError::InputNotSet("DcmControllerInputs"))?;
        finite_input("p_W_dcm", &i.p_W_dcm)?;
        finite_input("p_W_dcm_desired", &i.p_W_dcm_desired)?;
        finite_input("v_W_dcm_desired", &i.v_W_dcm_desired)?;
        self.output.p_W_zmp_desired = i.p_W_dcm_desired - self.b * i.v_W_dcm_desired
            + self.params.k_dcm * (i.p_W_dcm - i.p_W_dcm_desired);
        Ok(())
    }

    /// Desired ZMP r_zmp_d [m], world frame, horizontal plane.
    fn output(&self) -> &DcmControllerOutput {
        &self.output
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
        c.set_input(DcmControllerInputs {
            p_W_dcm: Vector2::new(f64::NAN, 0.0),
            ..Default::default()
        });
        assert_eq!(c.advance(), Err(ControlError::NonFiniteInput("p_W_dcm")));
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
            c.set_input(DcmControllerInputs {
                p_W_dcm: xi,
                p_W_dcm_desired: xi_d,
                v_W_dcm_desired: v,
            });
            c.advance().unwrap();
            let r = c.output().p_W_zmp_desired;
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
