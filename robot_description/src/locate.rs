//! Finding the iCubGazeboV2_5 URDF on this machine.

use std::path::{Path, PathBuf};

/// Environment variable that names the URDF file explicitly.
pub const URDF_ENV_VAR: &str = "ICUB_URDF";

/// Path of the URDF inside a Python prefix where the `icub-models` package is installed.
pub const URDF_IN_PREFIX: &str = "share/iCub/robots/iCubGazeboV2_5/model.urdf";

/// The URDF could not be found.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LocateError {
    #[error("URDF '{0}' (given explicitly) does not exist")]
    ExplicitMissing(PathBuf),
    #[error("URDF '{path}' (from ${var}) does not exist")]
    EnvMissing { var: &'static str, path: PathBuf },
    #[error(
        "iCubGazeboV2_5 URDF not found; looked in: {searched}. Install it with `make venv` \
         (pip package icub-models into the project's .venv), or set ${var} to the URDF's path"
    )]
    NotFound { searched: String, var: &'static str },
}

/// Resolves the iCubGazeboV2_5 URDF, in this order:
/// 1. `explicit`, when given;
/// 2. the file named by `$ICUB_URDF`;
/// 3. `<dir>/.venv/share/iCub/robots/iCubGazeboV2_5/model.urdf` for the current directory
///    and each of its ancestors, then for the running executable's ancestors (the project's
///    `.venv` next to `target/`).
pub fn locate_icub_urdf(explicit: Option<&Path>) -> Result<PathBuf, LocateError> {
    if let Some(path) = explicit {
        return if path.is_file() {
            Ok(path.to_path_buf())
        } else {
            Err(LocateError::ExplicitMissing(path.to_path_buf()))
        };
    }
    if let Some(value) = std::env::var_os(URDF_ENV_VAR) {
        let path = PathBuf::from(value);
        return if path.is_file() {
            Ok(path)
        } else {
            Err(LocateError::EnvMissing {
                var: URDF_ENV_VAR,
                path,
            })
        };
    }
    let mut roots: Vec<PathBuf> = Vec::new();
    if let Ok(cwd) = std::env::current_dir() {
        roots.extend(cwd.ancestors().map(Path::to_path_buf));
    }
    // The running executable's folders (target/release/… of the workspace): found at run
    // time, so no path of the build machine is compiled into binaries (the FMU).
    if let Ok(exe) = std::env::current_exe() {
        roots.extend(exe.ancestors().skip(1).map(Path::to_path_buf));
    }
    let mut searched = Vec::new();
    for root in roots {
        let candidate = root.join(".venv").join(URDF_IN_PREFIX);
        if candidate.is_file() {
            return Ok(candidate);
        }
        searched.push(candidate.display().to_string());
    }
    Err(LocateError::NotFound {
        searched: searched.join(", "),
        var: URDF_ENV_VAR,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn explicit_missing_path_is_named() {
        let err = locate_icub_urdf(Some(Path::new("/nonexistent/model.urdf"))).unwrap_err();
        assert!(err.to_string().contains("/nonexistent/model.urdf"), "{err}");
    }

    #[test]
    fn finds_the_project_venv() {
        // `make test` installs icub-models into the project's .venv before running tests.
        if std::env::var_os(URDF_ENV_VAR).is_none() {
            let path = locate_icub_urdf(None).expect("make venv installs icub-models");
            assert!(path.ends_with(URDF_IN_PREFIX));
        }
    }
}
