//! The components' parameter structs against the parameter table: every `Default` is the
//! table's default and every `validate()` accepts exactly the table's range (at its ends) and
//! refuses just outside with the table's error.

use walking_control::{
    ControlError, DcmControllerParameters, WbcParameters, ZmpComControllerParameters,
};
use walking_parameters::{gains, testing, Field};

fn dcm(p: &mut DcmControllerParameters) -> Vec<Field<'_>> {
    p.table_fields().into()
}

fn zmp_com(p: &mut ZmpComControllerParameters) -> Vec<Field<'_>> {
    p.table_fields().into()
}

fn wbc(p: &mut WbcParameters) -> Vec<Field<'_>> {
    p.table_fields().into()
}

fn wbc_default() -> WbcParameters {
    WbcParameters::with_torque_limits(vec![30.0; 23])
}

#[test]
fn defaults_are_the_table() {
    testing::assert_defaults(DcmControllerParameters::default(), dcm);
    testing::assert_defaults(ZmpComControllerParameters::default(), zmp_com);
    testing::assert_defaults(wbc_default(), wbc);
}

#[test]
fn validation_is_the_table() {
    let n =
        testing::assert_validation_is_the_table(
            &DcmControllerParameters::default(),
            dcm,
            DcmControllerParameters::validate,
        ) + testing::assert_validation_is_the_table(
            &ZmpComControllerParameters::default(),
            zmp_com,
            ZmpComControllerParameters::validate,
        ) + testing::assert_validation_is_the_table(&wbc_default(), wbc, WbcParameters::validate);
    assert!(n >= 100, "{n}");
}

#[test]
fn k_dcm_at_one_is_refused_with_the_table_error() {
    let p = DcmControllerParameters {
        k_dcm: 1.0,
        ..Default::default()
    };
    let e = p.validate().unwrap_err();
    assert!(matches!(e, ControlError::Parameter(_)), "{e}");
    assert_eq!(
        e.to_string(),
        gains::K_DCM.check(1.0).unwrap_err().to_string()
    );
}
