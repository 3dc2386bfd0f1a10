"""What a sweep task carries to a worker that shares no file system with the client.

The client reads the FMU, the simulator binary and the LCM message definitions once
(:func:`pack`); with a Dask client their bytes are scattered to every worker once (``broadcast``)
and each task names them by sha256. A worker (:func:`unpack`) keeps them in its scratch folder
under ``cache/<sha256>/<name>``, written atomically after checking the bytes' hash, so a file is
transferred and written once per worker, and re-checked by hash once per worker process before
use. The URDF comes from the worker's own environment (package ``icub-models``) and must have the
client's sha256; the worker's ``orchestration`` code must equal the client's (sha256 of the modules).

The run's artefacts go the other way: :func:`collect` reads a finished run folder into
``{relative name: bytes}`` and :func:`write_artefacts` writes them into the client's output folder.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import components, provenance
from .components import MissingComponent

_VERIFIED: set[Path] = set()  # cache files whose hash this process has checked


class BundleError(RuntimeError):
    """A shipped component is corrupt or the worker's environment differs from the client's."""


@dataclass
class Packed:
    """Client side: what every task of a sweep carries. `fmu`/`simulator` are bytes or Dask futures of them."""

    meta: dict[str, Any]
    fmu: Any
    simulator: Any
    lcm_definitions: dict[str, str]

    def args(self) -> tuple:
        return (self.fmu, self.simulator, self.lcm_definitions)


def pack(client=None) -> Packed:
    """Reads the local FMU, simulator and .lcm files; scatters the binaries to all workers when `client` is given."""
    comps = components.check_all(build=False, lcm_log=False)
    from .lcm_msgs import LCM_DIR
    defs = {p.name: p.read_text() for p in sorted(LCM_DIR.glob("*.lcm"))}
    if not defs:
        raise MissingComponent(f"no LCM message definitions (*.lcm) in {LCM_DIR}")
    fmu_b, sim_b = comps.fmu.read_bytes(), comps.simulator.read_bytes()
    meta = {"fmu": {"name": comps.fmu.name, "sha256": hashlib.sha256(fmu_b).hexdigest()},
            "simulator": {"name": comps.simulator.name, "sha256": hashlib.sha256(sim_b).hexdigest()},
            "urdf_sha256": provenance.sha256_file(comps.urdf), "code_sha256": provenance.code_sha256(),
            "provenance": {**provenance.git_commit(components.ROOT), "orchestration_version": provenance.__version__}}
    if client is not None:
        fmu_f = client.scatter(fmu_b, broadcast=True, hash=False)
        sim_f = client.scatter(sim_b, broadcast=True, hash=False)
        return Packed(meta, fmu_f, sim_f, defs)
    return Packed(meta, fmu_b, sim_b, defs)


def scratch_dir() -> Path:
    """`orchestration/` in the Dask worker's scratch folder (``dask worker --local-directory DIR``: DIR, which
    outlives the worker, unlike its per-worker ``dask-scratch-space/worker-*``), else $TMPDIR/orchestration-scratch."""
    try:
        from distributed import get_worker
        local = Path(get_worker().local_directory)
        d = (local.parent.parent if local.parent.name == "dask-scratch-space" else local) / "orchestration"
    except (ImportError, ValueError):
        d = Path(tempfile.gettempdir()) / "orchestration-scratch"
    d.mkdir(parents=True, exist_ok=True)
    return d


def _cached(name: str, sha: str, data: bytes | None, executable: bool) -> Path:
    path = scratch_dir() / "cache" / sha / name
    if path in _VERIFIED:
        return path
    if not path.is_file():
        if data is None:
            raise BundleError(f"{name} (sha256 {sha}) is not in the worker cache and the task did not carry it")
        got = hashlib.sha256(data).hexdigest()
        if got != sha:
            raise BundleError(f"{name}: received bytes have sha256 {got}, the client sent {sha}")
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=name + ".")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        os.chmod(tmp, 0o755 if executable else 0o644)
        os.replace(tmp, path)  # atomic: a parallel task never sees a half-written file
    got = provenance.sha256_file(path)
    if got != sha:
        raise BundleError(f"{path}: cached file has sha256 {got}, expected {sha} (delete it)")
    _VERIFIED.add(path)
    return path


def unpack(meta: dict[str, Any], fmu: bytes | None, simulator: bytes | None,
           lcm_definitions: dict[str, str] | None) -> components.Components:
    """Worker side: the run's components from the task, each checked by sha256."""
    if meta.get("code_sha256") and meta["code_sha256"] != provenance.code_sha256():
        raise BundleError(
            f"this worker's orchestration package ({provenance.PACKAGE_DIR}, code sha256 {provenance.code_sha256()[:12]}) "
            f"differs from the client's ({meta['code_sha256'][:12]}): install the client's version on the worker "
            "(`pip install .` in the repository, see orchestration/README.md)")
    urdf = components.check_urdf()
    if meta.get("urdf_sha256") and provenance.sha256_file(urdf) != meta["urdf_sha256"]:
        raise BundleError(f"the worker's URDF {urdf} differs from the client's (sha256 {meta['urdf_sha256'][:12]}): "
                          "install the same icub-models version (requirements.txt)")
    if lcm_definitions:
        from .lcm_msgs import walking
        walking(lcm_definitions)
    fmu_p = _cached(meta["fmu"]["name"], meta["fmu"]["sha256"], fmu, executable=False)
    sim_p = _cached(meta["simulator"]["name"], meta["simulator"]["sha256"], simulator, executable=True)
    return components.Components(simulator=sim_p, fmu=fmu_p, urdf=urdf, lcm_logger=_optional_logger())


def _optional_logger() -> Path | None:
    try:
        return components.check_lcm_logger()
    except MissingComponent:
        return None


def collect(run_dir: Path, names: set[str] | None = None) -> dict[str, bytes]:
    """The files of a finished run folder (only `names` when given), relative name -> bytes."""
    out = {}
    for p in sorted(Path(run_dir).rglob("*")):
        rel = p.relative_to(run_dir).as_posix()
        if p.is_file() and (names is None or rel in names):
            out[rel] = p.read_bytes()
    return out


def write_artefacts(dest: Path, artefacts: dict[str, bytes]) -> None:
    """Writes a run's returned files under `dest` (names must stay inside it)."""
    dest = Path(dest)
    dest.mkdir(parents=True, exist_ok=True)
    root = dest.resolve()
    for rel, data in artefacts.items():
        p = (dest / rel).resolve()
        if root not in p.parents:
            raise BundleError(f"artefact name {rel!r} leaves the run folder {dest}")
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)


def worker_environment() -> dict[str, Any]:
    """What a worker runs on (``client.run(worker_environment)``): working directory, PYTHONPATH, where the
    orchestration package is imported from, its code sha256 and the library versions."""
    return {"cwd": os.getcwd(), "pythonpath": os.environ.get("PYTHONPATH"), "package": str(provenance.PACKAGE_DIR),
            "code_sha256": provenance.code_sha256(), "versions": provenance.versions()}
