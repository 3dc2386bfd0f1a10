//! Random but consistent floating-base problems for the WBC tests and benchmark.
//!
//! A problem is built backwards from a known feasible point (ν̇*, τ*, w*): the contact bias
//! accelerations are chosen so that ν̇* satisfies the rigid contacts, and h so that the dynamics
//! M ν̇* + h = Sᵀτ* + Σ Jᵀ X w* hold, with w* strictly inside the wrench cones and τ* inside the
//! limits. Task references are set to what ν̇* achieves.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3, Vector3, Vector6};
use proptest::prelude::RngExt;
use proptest::test_runner::{RngAlgorithm, TestRng};
use walking_control::{WbcInputs, WbcParameters, LEFT, RIGHT};

pub struct Problem {
    pub inputs: WbcInputs,
    pub params: WbcParameters,
    pub nu_dot_star: DVector<f64>,
}

pub struct Rng(TestRng);

impl Rng {
    pub fn new(seed: u8) -> Self {
        Rng(TestRng::from_seed(RngAlgorithm::ChaCha, &[seed; 32]))
    }
    pub fn u(&mut self, a: f64) -> f64 {
        self.0.random_range(-a..a)
    }
    pub fn mat(&mut self, r: usize, c: usize, a: f64) -> DMatrix<f64> {
        DMatrix::from_fn(r, c, |_, _| self.u(a))
    }
    pub fn vec(&mut self, l: usize, a: f64) -> DVector<f64> {
        DVector::from_fn(l, |_, _| self.u(a))
    }
    pub fn v3(&mut self, a: f64) -> Vector3<f64> {
        Vector3::new(self.u(a), self.u(a), self.u(a))
    }
}

pub fn skew(p: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -p.z, p.y, p.z, 0.0, -p.x, -p.y, p.x, 0.0)
}

/// Joint index ranges of the synthetic legs (left: 0..6, right: 6..12); the rest are "upper body".
pub const LEG: [std::ops::Range<usize>; 2] = [0..6, 6..12];

/// Builds a problem with `n` ≥ 15 joints; `contact` says which feet carry load in the known
/// feasible point (a foot without load gets weight 0 and a swing reference).
pub fn problem(seed: u8, n: usize, contact: [bool; 2]) -> Problem {
    problem_with_load(seed, n, contact, contact)
}

/// As [`problem`], but a foot in `contact` carries load in the feasible point only if `loaded`.
pub fn problem_with_load(seed: u8, n: usize, contact: [bool; 2], loaded: [bool; 2]) -> Problem {
    assert!(n >= 15);
    let mut rng = Rng::new(seed);
    let nv = n + 6;
    let mut params = WbcParameters::with_torque_limits(vec![60.0; n]);
    params.contact_velocity_gain = 2.0;
    let mut inp = WbcInputs::zeros(n);

    // Mass matrix: SPD with a 33 kg base block.
    let b = rng.mat(nv, nv, 1.0);
    let mut m = &b * b.transpose() * 0.02;
    for k in 0..3 {
        m[(k, k)] += 33.0;
        m[(3 + k, 3 + k)] += 2.0;
    }
    for k in 6..nv {
        m[(k, k)] += 0.2;
    }
    inp.mass_matrix = m;
    inp.generalized_velocity = rng.vec(nv, 0.2);
    inp.joint_positions = rng.vec(n, 0.5);
    inp.joint_positions_desired = &inp.joint_positions + rng.vec(n, 0.05);

    let p_base = Vector3::new(0.0, 0.0, 0.6);
    let base_cols = |p: &Vector3<f64>| {
        let mut j = DMatrix::zeros(6, 6);
        j.view_mut((0, 0), (3, 3)).copy_from(&Matrix3::identity());
        j.view_mut((0, 3), (3, 3))
            .copy_from(&(-skew(&(p - p_base))));
        j.view_mut((3, 3), (3, 3)).copy_from(&Matrix3::identity());
        j
    };
    let nu_dot = rng.vec(nv, 1.0);
    let nu = inp.generalized_velocity.clone();
    let mut gen_force = DVector::zeros(nv);
    for (i, side) in [(LEFT, 1.0), (RIGHT, -1.0)] {
        let p = Vector3::new(rng.u(0.02), side * 0.07, 0.0);
        let rot = Rotation3::from_euler_angles(rng.u(0.05), rng.u(0.05), rng.u(0.3));
        let mut j = DMatrix::zeros(6, nv);
        j.view_mut((0, 0), (6, 6)).copy_from(&base_cols(&p));
        for c in LEG[i].clone() {
            let col = rng.vec(6, 0.6);
            j.column_mut(6 + c).copy_from(&col);
        }
        let f = &mut inp.feet[i];
        f.jacobian = j.clone();
        f.position = p;
        f.rotation = rot;
        let acc = &j * &nu_dot;
        let vel = &j * &nu;
        if contact[i] {
            f.contact_weight = 1.0;
            // J ν̇* + J̇ν + k_b J ν = 0.
            f.bias_acceleration = Vector6::from_iterator(
                (-&acc - params.contact_velocity_gain * &vel)
                    .iter()
                    .copied(),
            );
            // Wrench strictly inside the cone (contact frame), rotated to world.
            let load = if loaded[i] { 1.0 } else { 0.0 };
            let fz = load * 33.0 * walking_parameters::physics::GRAVITY / 2.0 * (1.0 + rng.u(0.2));
            let w_c = Vector6::new(
                rng.u(0.1) * fz,
                rng.u(0.1) * fz,
                fz,
                rng.u(0.01) * fz,
                rng.u(0.01) * fz,
                rng.u(0.003) * fz,
            );
            let fw = rot * w_c.fixed_rows::<3>(0).into_owned();
            let tw = rot * w_c.fixed_rows::<3>(3).into_owned();
            let w_w = DVector::from_vec(vec![fw.x, fw.y, fw.z, tw.x, tw.y, tw.z]);
            gen_force += j.transpose() * w_w;
        } else {
            f.contact_weight = 0.0;
            f.bias_acceleration = Vector6::from_iterator(rng.vec(6, 0.5).iter().copied());
            f.position_desired = p;
            f.rotation_desired = rot;
            f.velocity_desired = Vector6::from_iterator(vel.iter().copied());
            f.acceleration_desired =
                Vector6::from_iterator((&acc + f.bias_acceleration).iter().copied());
        }
    }
    // τ* inside half the limits.
    let tau = rng.vec(n, 30.0);
    for k in 0..n {
        gen_force[6 + k] += tau[k];
    }
    inp.bias_forces = gen_force - &inp.mass_matrix * &nu_dot;

    // CoM and torso tasks: references equal to what ν̇* achieves, PD errors zero.
    let mut jc = DMatrix::zeros(3, nv);
    jc.view_mut((0, 0), (3, 3)).copy_from(&Matrix3::identity());
    jc.view_mut((0, 3), (3, 3))
        .copy_from(&(-skew(&(Vector3::new(0.0, 0.0, 0.53) - p_base))));
    jc.view_mut((0, 6), (3, n)).copy_from(&rng.mat(3, n, 0.05));
    inp.com.jacobian = jc.clone();
    inp.com.bias_acceleration = rng.v3(0.2);
    inp.com.position = Vector3::new(0.0, 0.0, 0.53);
    inp.com.position_desired = inp.com.position;
    let v = &jc * &nu;
    inp.com.velocity_desired = Vector3::new(v[0], v[1], v[2]);
    let a = &jc * &nu_dot;
    inp.com.acceleration_desired = Vector3::new(a[0], a[1], a[2]) + inp.com.bias_acceleration;

    let mut jt = DMatrix::zeros(3, nv);
    jt.view_mut((0, 3), (3, 3)).copy_from(&Matrix3::identity());
    jt.view_mut((0, 6 + 12), (3, 3))
        .copy_from(&rng.mat(3, 3, 1.0));
    inp.torso.jacobian = jt.clone();
    inp.torso.bias_acceleration = rng.v3(0.2);
    inp.torso.rotation = Rotation3::from_euler_angles(rng.u(0.1), rng.u(0.1), rng.u(0.1));
    inp.torso.rotation_desired = inp.torso.rotation;
    let w = &jt * &nu;
    inp.torso.angular_velocity_desired = Vector3::new(w[0], w[1], w[2]);
    let al = &jt * &nu_dot;
    inp.torso.angular_acceleration_desired =
        Vector3::new(al[0], al[1], al[2]) + inp.torso.bias_acceleration;

    Problem {
        inputs: inp,
        params,
        nu_dot_star: nu_dot,
    }
}
