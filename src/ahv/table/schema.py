"""Reading and validating force-table files (the file schema of :mod:`ahv.table`)."""

from __future__ import annotations

import os
import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ahv.errors import (
    ConfigError,
)
from ahv.table.forcetable import CHOKE_AXES, SCHEMA_VERSION, SCHEMA_VERSION_NO_CHOKE, ForceTable
from ahv.table.grid import (
    AXIS_NAMES,
    AXIS_UNITS,
    DIMENSIONLESS_UNITS,
    EDGE_TOL,
    N_AXES,
    N_OUT,
    OUTPUT_UNITS,
    OUTPUT_VARIABLES,
    TableGrid,
)


class TableSchemaWarning(UserWarning):
    """A force-table file of the earlier schema (version "1", no ``phi_choke``) was loaded: choking is then
    read from its NaN nodes, as before the choking limit was stored."""


def _uniform_axis(name: str, values: np.ndarray) -> tuple[float, float, int]:
    if values.ndim != 1 or values.size < 2:
        raise ConfigError(f"table axis {name!r} must be 1-D with >= 2 nodes, got shape {values.shape}")
    if not np.isfinite(values).all():
        raise ConfigError(f"table axis {name!r} has non-finite values")
    diffs = np.diff(values)
    n = values.size
    step = (values[-1] - values[0]) / (n - 1)
    if not step > 0.0 or (diffs <= 0.0).any():
        raise ConfigError(f"table axis {name!r} must be strictly increasing")
    worst = float(np.max(np.abs(values - (values[0] + np.arange(n) * step))))
    if worst > EDGE_TOL * step + 4 * np.finfo(float).eps * float(np.max(np.abs(values))):
        raise ConfigError(
            f"table axis {name!r} is not uniform: a node deviates by {worst:.3g} from start + i * step "
            f"(step {step:.6g}); the lookup needs uniform axes"
        )
    return float(values[0]), float(values[-1]), n


def _check_units(kind: str, name: str, attrs: Mapping[str, Any], expected: str) -> None:
    got = attrs.get("units")
    if got is None:
        raise ConfigError(f"table {kind} {name!r} has no 'units' attribute; expected {expected!r}")
    got = str(got).strip()
    ok = got in DIMENSIONLESS_UNITS if expected in DIMENSIONLESS_UNITS else got == expected
    if not ok:
        raise ConfigError(f"table {kind} {name!r} has units {got!r}; expected {expected!r}")


def load_table(path: str | os.PathLike[str]) -> ForceTable:
    """Read and validate a force-table file (schema in the module docstring).

    Parameters
    ----------
    path : path
        A netCDF4 file written by :meth:`ForceTable.save` or by another tool in the same schema.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ConfigError
        If the file is not readable as netCDF4 or breaks the schema (missing dimension, variable or
        attribute, wrong units, non-uniform or non-increasing axis, +-inf data, wrong schema version);
        the message names what is wrong.

    Warns
    -----
    TableSchemaWarning
        For a schema-1 file (no ``phi_choke``): its lookups report choking for any cell with a NaN corner
        of non-zero weight, as before, so its usable envelope ends up to one phi step short of the model's.
    """
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"force table file {str(path)!r} does not exist")
    try:
        ds = xr.open_dataset(path, engine="h5netcdf")
    except Exception as exc:  # noqa: BLE001 - any reader failure means "not a table file"
        raise ConfigError(
            f"{path}: not a readable netCDF4 force table ({type(exc).__name__}: {exc})"
        ) from exc
    with ds:
        try:
            return _from_dataset(ds, path)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from exc
        except (OSError, ValueError, KeyError) as exc:
            raise ConfigError(f"{path}: unreadable force table ({type(exc).__name__}: {exc})") from exc


def _from_dataset(ds: Any, path: Path | None) -> ForceTable:
    version = ds.attrs.get("schema_version")
    supported = (SCHEMA_VERSION_NO_CHOKE, SCHEMA_VERSION)
    if version is None:
        raise ConfigError(f"missing global attribute 'schema_version' (expected one of {supported})")
    if str(version) not in supported:
        raise ConfigError(f"schema_version={version!r} is not supported (expected one of {supported})")
    axes = []
    for name in AXIS_NAMES:
        if name not in ds.dims:
            raise ConfigError(f"missing dimension {name!r} (required axes: {', '.join(AXIS_NAMES)})")
        if name not in ds.coords:
            raise ConfigError(f"dimension {name!r} has no coordinate variable")
        coord = ds.coords[name]
        _check_units("axis", name, coord.attrs, AXIS_UNITS[name])
        axes.append(_uniform_axis(name, np.asarray(coord.values, dtype=np.float64)))
    grid = TableGrid(*(tuple(ax[j] for ax in axes) for j in range(3)))
    data = np.empty((grid.n_nodes, N_OUT))
    for j, name in enumerate(OUTPUT_VARIABLES):
        if name not in ds.data_vars:
            raise ConfigError(f"missing data variable {name!r} (required: {', '.join(OUTPUT_VARIABLES)})")
        var = ds[name]
        if set(var.dims) != set(AXIS_NAMES) or len(var.dims) != N_AXES:
            raise ConfigError(f"variable {name!r} has dimensions {var.dims}; expected {AXIS_NAMES}")
        _check_units("variable", name, var.attrs, OUTPUT_UNITS[name])
        values = np.asarray(var.transpose(*AXIS_NAMES).values, dtype=np.float64)
        if np.isinf(values).any():
            raise ConfigError(f"variable {name!r} contains +-inf (use NaN for nodes without data)")
        data[:, j] = values.reshape(-1)
    status = None
    if "status" in ds.data_vars:
        var = ds["status"]
        if set(var.dims) != set(AXIS_NAMES) or len(var.dims) != N_AXES:
            raise ConfigError(f"variable 'status' has dimensions {var.dims}; expected {AXIS_NAMES}")
        status = np.asarray(var.transpose(*AXIS_NAMES).values).reshape(-1).astype(np.int8)
    choke = None
    if str(version) == SCHEMA_VERSION:
        if "phi_choke" not in ds.data_vars:
            raise ConfigError(
                f"missing data variable 'phi_choke' (required by schema_version {SCHEMA_VERSION!r}, "
                f"dimensions {CHOKE_AXES})"
            )
        var = ds["phi_choke"]
        if set(var.dims) != set(CHOKE_AXES) or len(var.dims) != len(CHOKE_AXES):
            raise ConfigError(f"variable 'phi_choke' has dimensions {var.dims}; expected {CHOKE_AXES}")
        _check_units("variable", "phi_choke", var.attrs, "1")
        choke = np.asarray(var.transpose(*CHOKE_AXES).values, dtype=np.float64).reshape(-1)
        if np.isneginf(choke).any() or (choke < 0.0).any():
            raise ConfigError("variable 'phi_choke' has negative values (Phi_choke >= 0; NaN = no limit)")
    else:
        where = f" {str(path)!r}" if path is not None else ""
        warnings.warn(
            f"force table{where} has schema_version {SCHEMA_VERSION_NO_CHOKE!r} (no 'phi_choke' variable): "
            f"thermal choking is read from its NaN nodes, so a cell with a NaN corner of non-zero weight is "
            f"reported choked and the usable envelope ends up to one phi step short of the model's; add "
            f"phi_choke (schema {SCHEMA_VERSION!r}) or rebuild the table for the exact limit",
            TableSchemaWarning,
            stacklevel=3,
        )
    attrs = {k: str(v) for k, v in ds.attrs.items()}
    return ForceTable(grid, data, status, attrs, path=path, choke=choke)
