//! Flat f64 (little-endian) records of whole-body QP inputs and the torques they produced, for
//! replaying QPs recorded in closed-loop walks with pushes.
#![allow(dead_code)]

use nalgebra::{DMatrix, DVector, Matrix3, Rotation3};
use walking_control::{WbcInputs, WbcOutputs, WbcStatus, NUM_FEET};

fn mat(out: &mut Vec<f64>, m: &DMatrix<f64>) {
    out.extend_from_slice(m.as_slice());
}
fn sl(out: &mut Vec<f64>, s: &[f64]) {
    out.extend_from_slice(s);
}
fn rot(out: &mut Vec<f64>, r: &Rotation3<f64>) {
    out.extend_from_slice(r.matrix().as_slice());
}

/// Appends the inputs, the status (1 solved, 2 fallback) and the torques of one tick.
pub fn push_record(out: &mut Vec<f64>, i: &WbcInputs, o: &WbcOutputs) {
    mat(out, &i.mass_matrix);
    sl(out, i.bias_forces.as_slice());
    sl(out, i.generalized_velocity.as_slice());
    sl(out, i.joint_positions.as_slice());
    sl(out, i.joint_positions_desired.as_slice());
    for f in &i.feet {
        mat(out, &f.jacobian);
        sl(out, f.bias_acceleration.as_slice());
        sl(out, f.position.as_slice());
        rot(out, &f.rotation);
        out.push(f.contact_weight);
        sl(out, f.position_desired.as_slice());
        rot(out, &f.rotation_desired);
        sl(out, f.velocity_desired.as_slice());
        sl(out, f.acceleration_desired.as_slice());
    }
    let c = &i.com;
    mat(out, &c.jacobian);
    sl(out, c.bias_acceleration.as_slice());
    sl(out, c.position.as_slice());
    sl(out, c.position_desired.as_slice());
    sl(out, c.velocity_desired.as_slice());
    sl(out, c.acceleration_desired.as_slice());
    let t = &i.torso;
    mat(out, &t.jacobian);
    sl(out, t.bias_acceleration.as_slice());
    rot(out, &t.rotation);
    rot(out, &t.rotation_desired);
    sl(out, t.angular_velocity_desired.as_slice());
    sl(out, t.angular_acceleration_desired.as_slice());
    out.push(match o.status {
        WbcStatus::Solved => 1.0,
        WbcStatus::Fallback => 2.0,
        WbcStatus::NotRun => 0.0,
    });
    sl(out, o.joint_torques.as_slice());
}

/// Reads records written by [`push_record`] for n joints: (inputs, status code, torques).
pub struct Reader<'a> {
    data: &'a [f64],
    pos: usize,
}

impl<'a> Reader<'a> {
    pub fn new(data: &'a [f64]) -> Self {
        Self { data, pos: 0 }
    }
    fn take(&mut self, k: usize) -> &'a [f64] {
        let s = &self.data[self.pos..self.pos + k];
        self.pos += k;
        s
    }
    fn mat(&mut self, m: &mut DMatrix<f64>) {
        let k = m.len();
        m.as_mut_slice().copy_from_slice(self.take(k));
    }
    fn vec(&mut self, v: &mut [f64]) {
        let k = v.len();
        v.copy_from_slice(self.take(k));
    }
    fn rot(&mut self) -> Rotation3<f64> {
        Rotation3::from_matrix_unchecked(Matrix3::from_column_slice(self.take(9)))
    }
    /// Next record into `i`; returns (status code, torques) or `None` at the end.
    pub fn next_into(&mut self, i: &mut WbcInputs) -> Option<(f64, DVector<f64>)> {
        if self.pos >= self.data.len() {
            return None;
        }
        self.mat(&mut i.mass_matrix);
        self.vec(i.bias_forces.as_mut_slice());
        self.vec(i.generalized_velocity.as_mut_slice());
        self.vec(i.joint_positions.as_mut_slice());
        self.vec(i.joint_positions_desired.as_mut_slice());
        for k in 0..NUM_FEET {
            let f = &mut i.feet[k];
            self.mat(&mut f.jacobian);
            self.vec(f.bias_acceleration.as_mut_slice());
            self.vec(f.position.as_mut_slice());
            f.rotation = self.rot();
            f.contact_weight = self.take(1)[0];
            self.vec(f.position_desired.as_mut_slice());
            f.rotation_desired = self.rot();
            self.vec(f.velocity_desired.as_mut_slice());
            self.vec(f.acceleration_desired.as_mut_slice());
        }
        let c = &mut i.com;
        self.mat(&mut c.jacobian);
        self.vec(c.bias_acceleration.as_mut_slice());
        self.vec(c.position.as_mut_slice());
        self.vec(c.position_desired.as_mut_slice());
        self.vec(c.velocity_desired.as_mut_slice());
        self.vec(c.acceleration_desired.as_mut_slice());
        let t = &mut i.torso;
        self.mat(&mut t.jacobian);
        self.vec(t.bias_acceleration.as_mut_slice());
        t.rotation = self.rot();
        t.rotation_desired = self.rot();
        self.vec(t.angular_velocity_desired.as_mut_slice());
        self.vec(t.angular_acceleration_desired.as_mut_slice());
        let status = self.take(1)[0];
        let n = i.joint_positions.len();
        let tau = DVector::from_column_slice(self.take(n));
        Some((status, tau))
    }
}

pub fn write_f64(path: &std::path::Path, data: &[f64]) {
    let bytes: Vec<u8> = data.iter().flat_map(|v| v.to_le_bytes()).collect();
    std::fs::create_dir_all(path.parent().unwrap()).unwrap();
    std::fs::write(path, bytes).unwrap();
}

pub fn read_f64(path: &std::path::Path) -> Vec<f64> {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
        .collect()
}
