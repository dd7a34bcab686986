"""A disk that fills during a run: writes into one folder fail with ENOSPC after k files
(for the tests of results written to a fallback folder)."""

import builtins
import errno
import io
import pathlib

import xarray as xr


def fill_disk_after(monkeypatch, folder: pathlib.Path, k: int) -> list[str]:
    """Every writer (open, Path.write_text, PIL, to_netcdf) into `folder` fails with ENOSPC
    from the (k+1)-th file on, the first of them half-written (the disk filled in its
    middle); returns the names of the files that were written."""
    written: list[str] = []
    failed: list[str] = []

    def check(path, mode="r"):
        p = pathlib.Path(path) if isinstance(path, (str, pathlib.PurePath)) else None
        if p is None or p.parent != folder or not any(c in mode for c in "wax+"):
            return
        if p.name not in written:
            if len(written) >= k:
                if not failed:
                    failed.append(p.name)
                    with real_open(p, "wb") as f:
                        f.write(b"half a file")
                raise OSError(errno.ENOSPC, "No space left on device", str(p))
            written.append(p.name)

    real_open, real_io_open, real_to_netcdf = builtins.open, io.open, xr.Dataset.to_netcdf

    def fake_open(file, mode="r", *args, **kwargs):
        check(file, mode)
        return real_open(file, mode, *args, **kwargs)

    def fake_io_open(file, mode="r", *args, **kwargs):
        check(file, mode)
        return real_io_open(file, mode, *args, **kwargs)

    def fake_to_netcdf(self, path=None, *args, **kwargs):
        check(path, "w")
        return real_to_netcdf(self, path, *args, **kwargs)

    monkeypatch.setattr(builtins, "open", fake_open)
    monkeypatch.setattr(io, "open", fake_io_open)
    monkeypatch.setattr(xr.Dataset, "to_netcdf", fake_to_netcdf)
    return written
