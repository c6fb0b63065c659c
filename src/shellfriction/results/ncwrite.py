"""The netCDF-4 file of a result's dataset written with h5netcdf directly, from
:func:`~shellfriction.results.dataset.dataset_spec` (plain arrays and attributes).

Hand-written because xarray's writer, in an environment that has dask (the ``[dask]`` extra),
imports dask.array and dask.distributed on every write (0.5 s, more than the solve of the
paper's case); the file is the one xarray writes for the same dataset (``Dataset.to_netcdf``
with engine h5netcdf and no fill values): the same dimensions, variables, dtypes and attributes,
with the CF ``coordinates`` attribute that xarray derives (a data variable lists the non-index
coordinates whose dimensions are among its own; the others go into a global ``coordinates``),
so that :func:`xarray.open_dataset` reads back an identical Dataset (tested). Needs h5netcdf and
h5py (the ``[io]`` extra), not xarray.
"""

from __future__ import annotations

import io

__all__ = ["available", "spec_bytes", "write_spec"]


def available() -> bool:
    """Whether h5netcdf and h5py are importable."""
    try:
        import h5netcdf  # noqa: F401
        import h5py  # noqa: F401
    except ImportError:
        return False
    return True


def _coordinates_attrs(coords: dict, data_vars: dict) -> tuple[dict, str]:
    """({variable: its ``coordinates`` text}, the global ``coordinates`` text) of xarray's CF
    encoding: the non-index coordinates (a coordinate that is not the dimension of its name)
    whose dimensions are a subset of a variable's, sorted by name."""
    non_index = {k: set(v[0]) for k, v in coords.items() if v[0] != (k,)}
    per_var = {}
    written = set()
    for name, (dims, _, attrs) in {**data_vars, **coords}.items():
        if name in non_index or "coordinates" in attrs:
            continue
        mine = sorted(c for c, cd in non_index.items() if name not in dims and cd <= set(dims))
        if mine:
            per_var[name] = " ".join(mine)
            written.update(mine)
    return per_var, " ".join(sorted(set(non_index) - written))


def spec_bytes(spec: tuple) -> memoryview:
    """The netCDF-4 file of ``spec`` = (coords, data_vars, attrs) of
    :func:`~shellfriction.results.dataset.dataset_spec`, built in memory (HDF5 never meets a
    full disk: see :func:`shellfriction.results.netcdf.result_file`)."""
    buf = io.BytesIO()
    write_spec(buf, spec)
    return buf.getbuffer()


def write_spec(target, spec: tuple) -> None:
    """Write the netCDF-4 file of ``spec`` into ``target`` (a path or a binary file object)."""
    import h5netcdf

    coords, data_vars, attrs = spec
    per_var, global_coords = _coordinates_attrs(coords, data_vars)
    sizes = {}
    for dims, data, _ in (*data_vars.values(), *coords.values()):
        for d, n in zip(dims, data.shape):
            if sizes.setdefault(d, n) != n:
                raise ValueError(f"dimension {d!r} has lengths {sizes[d]} and {n}")
    with h5netcdf.File(target, "w") as f:
        f.dimensions = sizes
        for name, (dims, data, var_attrs) in (*data_vars.items(), *coords.items()):
            v = f.create_variable(name, dims, data.dtype, data=data)
            for k, val in var_attrs.items():
                v.attrs[k] = val
            if name in per_var:
                v.attrs["coordinates"] = per_var[name]
        for k, val in attrs.items():
            f.attrs[k] = val
        if global_coords:
            f.attrs["coordinates"] = global_coords
