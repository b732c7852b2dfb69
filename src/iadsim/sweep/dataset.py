"""Sweep results as an :class:`xarray.Dataset`: one dimension per swept parameter.

Every variable has ``units`` (where it has any) and ``long_name`` attributes; the global
attributes hold the spec (JSON and TOML), its content hash, the resolved first case (every
physical value of vehicle, environment and case), and the package versions.  No wall-clock
time is recorded, so an interrupted-and-resumed sweep gives an identical dataset.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import json
import os
import tempfile
import threading
from pathlib import Path

import numpy as np
import xarray as xr

from iadsim import __version__, provenance
from iadsim.sweep.spec import SweepSpec, parameter_attributes

#: Per-case result variables: name -> (kind, units or None, long name).  kind: 'f' float,
#: 'i' integer, 'b' boolean, 's' string.
RESULTS = {
    "b1_per_s": ("f", "1/s", "fitted decay constant B1 of mode 1 (lower frequency), eq 28"),
    "omega1_rad_s": ("f", "rad/s", "fitted angular frequency of mode 1"),
    "b2_per_s": ("f", "1/s", "fitted decay constant B2 of mode 2"),
    "omega2_rad_s": ("f", "rad/s", "fitted angular frequency of mode 2"),
    "b_long_per_s": ("f", "1/s", "fitted B of the lower-frequency oscillatory mode (paper's B)"),
    "r2": ("f", "1", "coefficient of determination of the eq-28 fit"),
    "fit_accepted": ("b", None, "fit counts (R^2 > 0.99 and an oscillatory mode found)"),
    "fit_reason": ("s", None, "why the fit does not count ('' when accepted)"),
    "fit_refinement": ("s", None, "how the fit's refinement ended where it did not converge "
                       "('' when it did)"),
    "linear_decay_per_s": ("f", "1/s", "Re(lambda) of the linearised mode matching the fitted "
                           "omega (aeroshell-pitch mode when there is no fitted omega)"),
    "linear_omega_rad_s": ("f", "rad/s", "|Im(lambda)| of that linearised mode"),
    "linear_mode_kind": ("s", None, "kind of that linearised mode"),
    "least_damped_decay_per_s": ("f", "1/s", "Re(lambda) of the least-damped oscillatory mode "
                                 "of the linearisation at the initial condition"),
    "least_damped_omega_rad_s": ("f", "rad/s", "|Im(lambda)| of that least-damped mode"),
    "least_damped_mode_kind": ("s", None, "kind of that least-damped mode"),
    "regime": ("s", None, "stability regime: divergent, stable, limit-cycle or "
               "dynamically-unstable (docs/analysis.md section 3); in 3-D divergent, "
               "stable, coning or dynamically-unstable (iadsim.analysis.regime3d)"),
    "start_amplitude_deg": ("f", "deg", "oscillation amplitude at the start (regime measure)"),
    "end_amplitude_deg": ("f", "deg", "oscillation amplitude at the end (regime measure)"),
    "limit_cycle_amplitude_deg": ("f", "deg", "mean |alpha| of the extrema over the settled "
                                  "last ten cycles of a limit-cycle run (NaN for any other "
                                  "regime)"),
    "settled_growth_per_cycle": ("f", "1", "largest |sigma| 2 pi / omega over the last nine "
                                 "growth windows (the limit-cycle test; settled at <= 1e-3)"),
    "growth_rate_at_stop_per_s": ("f", "1/s", "local growth rate sigma = d ln A / dt of the "
                                  "alpha envelope in the last two-cycle window (> 0 grows; "
                                  "NaN: growth_reason)"),
    "growth_rate_min_per_s": ("f", "1/s", "smallest sigma over the fitted two-cycle windows"),
    "growth_rate_max_per_s": ("f", "1/s", "largest sigma over the fitted two-cycle windows"),
    "growth_windows": ("i", "1", "two-cycle windows fitted for sigma (of one per cycle)"),
    "growth_reason": ("s", None, "why growth_rate_at_stop_per_s is NaN ('' when it is not)"),
    "final_time_s": ("f", "s", "time the run stopped"),
    "final_mach": ("f", "1", "Mach number where the run stopped"),
    "final_alpha_deg": ("f", "deg", "aeroshell angle of attack where the run stopped"),
    "final_altitude_m": ("f", "m", "altitude where the run stopped"),
    "max_abs_alpha_deg": ("f", "deg", "largest |alpha| of the aeroshell over the run"),
    "final_amplitude_deg": ("f", "deg", "largest |alpha| of the aeroshell over the last second "
                            "of the run (the whole run when shorter)"),
    "max_abs_delta_theta_deg": ("f", "deg", "largest |theta - theta'| (hinge angle) over the "
                                "run"),
    **{name: ("f", units, text) for name, (units, text) in {
        "max_total_alpha_deg": ("deg", "largest total angle of attack alpha_T of the "
                                "aeroshell over the run (planar: max |alpha|)"),
        "final_total_alpha_amplitude_deg": ("deg", "largest alpha_T over the last second of "
                                            "the run"),
        "final_total_alpha_deg": ("deg", "alpha_T where the run stopped"),
        "max_abs_beta_deg": ("deg", "largest |sideslip| of the aeroshell over the run "
                             "(planar: 0)"),
        "final_beta_deg": ("deg", "sideslip where the run stopped"),
        "max_abs_delta_psi_deg": ("deg", "largest |yaw bend| (hinge phi_z) over the run"),
        "final_roll_rate_deg_s": ("deg/s", "aeroshell roll rate p where the run stopped"),
        "coning_angle_deg": ("deg", "mean alpha_T over the last quarter of a coning 3-D run "
                             "(NaN for any other regime)"),
        "coning_rate_deg_s": ("deg/s", "turning rate of the non-rolling complex angle of a "
                              "coning 3-D run (NaN for any other regime)"),
        "turns": ("1", "revolutions of the non-rolling complex angle beta_nr + i alpha_nr "
                  "over a 3-D run (NaN for a planar run)"),
    }.items()},
    "termination": ("s", None, "stop reason: mach, alpha, alpha_iad, duration or "
                    "solver-failure"),
    "status": ("s", None, "solver status: success or failed"),
    "message": ("s", None, "solver message of a failed case ('' otherwise)"),
    "solver": ("s", None, "diffrax solver that integrated the case"),
    "num_steps": ("i", "1", "solver steps (accepted and rejected)"),
    "num_rejected": ("i", "1", "rejected solver steps"),
    "spectral_radius_per_s": ("f", "1/s", "largest |eigenvalue| of the Jacobian at t = 0 "
                              "(stiffness; selects the solver)"),
}

#: Variables of a linear-only map (modes at the trim, no integration).
LINEAR_RESULTS = {
    "linear_decay_per_s": ("f", "1/s", "Re(lambda) of the lowest-frequency oscillatory mode "
                           "at the trim (the linear counterpart of the fitted B)"),
    "linear_omega_rad_s": ("f", "rad/s", "|Im(lambda)| of that mode"),
    "max_decay_per_s": ("f", "1/s", "largest Re(lambda) over all modes"),
    "spectral_radius_per_s": ("f", "1/s", "largest |eigenvalue| at the trim"),
}
MODE_RESULTS = {
    "mode_decay_per_s": ("f", "1/s", "Re(lambda) of each mode (conjugate pairs once, sorted "
                         "by frequency then decay as iadsim.analysis.modes)"),
    "mode_omega_rad_s": ("f", "rad/s", "|Im(lambda)| of each mode"),
}

_FILL = {"f": np.nan, "i": -1, "b": False, "s": ""}


def empty_results(size: int, catalogue: dict = RESULTS) -> dict[str, np.ndarray]:
    """Arrays to fill, one per variable of ``catalogue``."""
    out = {}
    for name, (kind, _, _) in catalogue.items():
        dtype = {"f": float, "i": np.int64, "b": bool, "s": object}[kind]
        out[name] = np.full(size, _FILL[kind], dtype=dtype)
    return out


def _attrs(units, long_name) -> dict:
    attrs = {"long_name": long_name}
    if units is not None:
        attrs["units"] = units
    return attrs


def assemble(spec: SweepSpec, results: dict[str, np.ndarray], interface: dict,
             base_config: dict, catalogue: dict = RESULTS, extra: dict | None = None):
    """The dataset of a sweep.

    Parameters
    ----------
    results
        Per-case arrays (length ``spec.size``, flat C order) for the ``catalogue``.
    interface
        Per-case ``kappa_hat``, ``eta_hat``, ``kappa_nm_per_rad``, ``eta_nms_per_rad``.
    base_config
        :func:`iadsim.sweep.cases.describe_base` output.
    extra
        Further variables {name: (array of shape spec.shape + (k,), extra dim, attrs)}.
    """
    dims, shape = spec.dims, spec.shape
    data_vars = {}
    for name, (kind, units, long_name) in catalogue.items():
        values = np.asarray(results[name]).reshape(shape)
        if kind == "s":
            values = values.astype(str)
        data_vars[name] = (dims, values, _attrs(units, long_name))
    for name, (values, extra_dim, attrs) in (extra or {}).items():
        data_vars[name] = (dims + (extra_dim,), values, attrs)
    coords = {}
    for axis in spec.axes:
        coords[axis.path] = ((axis.path,), _coordinate(axis),
                             {**parameter_attributes(axis.path), "scale": axis.scale})
    if spec.points:
        coords["point"] = (("point",), np.arange(spec.points[0].size),
                           {"long_name": "index of a listed point"})
        for axis in spec.points:
            coords[axis.path] = (("point",), _coordinate(axis), parameter_attributes(axis.path))
    swept = {axis.path for axis in spec.axes + spec.points}
    for name in INTERFACE_COORDINATES:
        path = f"interface.{name}"
        if path not in swept:
            coords[path] = (dims, np.asarray(interface[name], dtype=float).reshape(shape),
                            parameter_attributes(path))
    dataset = xr.Dataset(data_vars, coords=coords)
    dataset.attrs = global_attributes(spec, base_config)
    return dataset


#: The interface of every case, as coordinates ``interface.<name>`` where not swept.
INTERFACE_COORDINATES = ("kappa_hat", "eta_hat", "kappa_nm_per_rad", "eta_nms_per_rad")


def _coordinate(axis) -> np.ndarray:
    if axis.numeric:
        return np.asarray(axis.values, dtype=float)
    return np.asarray([str(v).lower() if isinstance(v, bool) else v for v in axis.values],
                      dtype=str)


def global_attributes(spec: SweepSpec, base_config: dict) -> dict:
    jax, diffrax = (importlib.metadata.version(name) for name in ("jax", "diffrax"))
    return {
        "title": f"iadsim sweep, {spec.case_name} case",
        "source": f"iadsim {__version__} (JAX {jax}, diffrax {diffrax}, float64)",
        "iadsim_version": __version__,
        "case": spec.case_name,
        "spec_hash": spec.content_hash(),
        "spec_json": spec.to_json(),
        "spec_toml": spec.to_toml(),
        "base_config_json": json.dumps(base_config, sort_keys=True, default=str),
        "dimensions": ", ".join(spec.dims),
        # (the first case's motion model: its regimes' vocabulary, iadsim.montecarlo.statistics)
        "motion": str(base_config.get("config", {}).get("case", {}).get("motion", "planar")),
        "Conventions": "CF-1.8",
        # The kernels that rounded it (of the assembling process; the workers inherit its
        # environment): a sweep's last bits depend on them (docs/sweeps.md).
        "blas_kernels": provenance.blas_kernels(),
        "xla_cpu_isa": provenance.xla_isa(),
    }


def _atomic_path(path: Path):
    """A temporary file next to ``path`` (same file system, so ``os.replace`` is atomic),
    with the permissions a plain ``open`` would give (mkstemp's are 0600)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(handle)
    os.chmod(temp, 0o666 & ~_umask())
    return Path(temp)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


#: One NetCDF file read or written at a time in this process: the netCDF4 library (HDF5) is
#: not safe to call from two threads at once (two threads of ``iadsim reproduce`` reading
#: two finished maps at once crashed the process with a segmentation fault).
NETCDF_LOCK = threading.Lock()


#: What xarray imports on its first Dataset (``dask.array``, to tell dask arrays from
#: numpy's: 0.27 s) and on its first NetCDF write (dask's scheduler lookup imports
#: ``distributed``: 0.11 s; the netCDF4 engine), measured on a warm 64-case sweep.
XARRAY_LAZY_IMPORTS = {"dataset": ("dask.array",), "writing": ("distributed", "netCDF4")}


def preload_lazy_imports(*, writing: bool) -> None:
    """Import :data:`XARRAY_LAZY_IMPORTS` now (those that import; ``writing``: the writer's
    too): a sweep does this while its chunks compute, so that assembling and writing its
    dataset do not wait for them."""
    names = XARRAY_LAZY_IMPORTS["dataset"] + (XARRAY_LAZY_IMPORTS["writing"] if writing else ())
    for name in names:
        try:
            importlib.import_module(name)
        except Exception:  # noqa: BLE001 -- optional: xarray itself reports a broken one
            continue


def write_netcdf(dataset, path: Path | str) -> Path:
    """Write the dataset to NetCDF-4 (written to a temporary file, then moved in place)."""
    path = Path(path)
    temp = _atomic_path(path)
    try:
        with NETCDF_LOCK:
            dataset.to_netcdf(temp, engine="netcdf4")
        os.replace(temp, path)
    finally:
        if temp.exists():
            temp.unlink()
    return path


def write_csv(dataset, path: Path | str) -> Path:
    """Flat CSV: one row per case, the coordinates first, then every scalar variable."""
    path = Path(path)
    scalar = [name for name, var in dataset.data_vars.items()
              if "mode" not in var.dims and "sample" not in var.dims]
    frame = dataset[scalar].to_dataframe().reset_index()
    temp = _atomic_path(path)
    try:
        frame.to_csv(temp, index=False)
        os.replace(temp, path)
    finally:
        if temp.exists():
            temp.unlink()
    return path


def read(path: Path | str):
    """Open a sweep dataset written by :func:`write_netcdf` (loaded into memory)."""
    with NETCDF_LOCK, xr.open_dataset(path, engine="netcdf4") as dataset:
        return dataset.load()
