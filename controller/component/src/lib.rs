//! The one shape of the walking controller's components, after the BipedalLocomotionFramework's
//! `Advanceable`: initialise from parameters, set the inputs, advance one step, read the outputs.
//!
//! The planner, the step adaptation, the DCM controller, the ZMP–CoM controller and the
//! whole-body QP implement [`Advanceable`]; the controller node runs each the same way, once
//! per tick:
//!
//! ```
//! use walking_component::Advanceable;
//!
//! /// A first-order low-pass filter y ← y + a (u − y), as a component.
//! struct LowPass { a: f64, u: f64, y: f64 }
//!
//! #[derive(Debug)]
//! struct BadGain(f64);
//! impl std::fmt::Display for BadGain {
//!     fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
//!         write!(f, "gain a = {} is outside (0, 1]", self.0)
//!     }
//! }
//! impl std::error::Error for BadGain {}
//!
//! impl Advanceable for LowPass {
//!     type Parameters = f64;
//!     type Input = f64;
//!     type Output = f64;
//!     type Error = BadGain;
//!     fn initialise(a: f64) -> Result<Self, BadGain> {
//!         if a > 0.0 && a <= 1.0 { Ok(LowPass { a, u: 0.0, y: 0.0 }) } else { Err(BadGain(a)) }
//!     }
//!     fn input_mut(&mut self) -> &mut f64 { &mut self.u }
//!     fn advance(&mut self) -> Result<(), BadGain> {
//!         self.y += self.a * (self.u - self.y);
//!         Ok(())
//!     }
//!     fn output(&self) -> &f64 { &self.y }
//! }
//!
//! let mut f = LowPass::initialise(0.5)?;
//! f.set_input(2.0);
//! f.advance()?;
//! assert_eq!(*f.output(), 1.0);
//! assert!(LowPass::initialise(0.0).is_err());
//! # Ok::<(), BadGain>(())
//! ```
//!
//! Rules every implementation keeps: [`Advanceable::initialise`] validates the parameters (the
//! error names the parameter); [`Advanceable::advance`] validates the inputs (the error names
//! the input) and leaves the outputs of the last successful step in place when it fails; nothing
//! allocates after `initialise` (a component documents any exception, e.g. a re-plan).

/// A component advanced once per control step (see the crate documentation).
pub trait Advanceable: Sized {
    /// What [`Advanceable::initialise`] builds the component from.
    type Parameters;
    /// Inputs of one step, written in place ([`Advanceable::input_mut`]) so that large inputs
    /// (matrices) are never copied.
    type Input;
    /// Outputs of the last successful step.
    type Output;
    /// Why initialising or advancing failed.
    type Error: std::error::Error + 'static;

    /// Builds the component from validated parameters.
    fn initialise(parameters: Self::Parameters) -> Result<Self, Self::Error>;

    /// The inputs of the next [`Advanceable::advance`], to be written in place.
    fn input_mut(&mut self) -> &mut Self::Input;

    /// Sets all inputs of the next [`Advanceable::advance`] at once (for small inputs).
    fn set_input(&mut self, input: Self::Input) {
        *self.input_mut() = input;
    }

    /// Checks the inputs and advances one step.
    fn advance(&mut self) -> Result<(), Self::Error>;

    /// Outputs of the last successful [`Advanceable::advance`].
    fn output(&self) -> &Self::Output;
}
