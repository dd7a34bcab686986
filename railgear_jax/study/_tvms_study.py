"""The paper's TVMS study (Section 4.1, Figs. 4-6) and the summary of one spall's effect.

Fig. 4: spall lengths 4, 8, 12, 16, 20 mm at width = depth = 4 mm;
Fig. 5: widths at length 10 mm, depth 4 mm (the paper does not list them; 2..6 mm are the
        widths that fit on the 22-tooth pinion's active flank centred on the pitch circle);
Fig. 6: depths at length 10 mm, width 4 mm (1..5 mm, likewise not listed in the paper).
All spalls sit on pinion tooth 0, centred on the pitch circle. Sizes in mm only here, at the
edge; everything computed is SI.
"""

from __future__ import annotations

import dataclasses
import json
import math
import pathlib

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._defaults import DEFAULT_POINTS_PER_MESH, DEFAULT_SPALL_SIZE
from ..gear._geometry import GearPair
from ..gear._spall import Spall, validate_spalls
from ..gear._tvms import PEMQuadrature, stiffness_table

_DEFAULT_MM = DEFAULT_SPALL_SIZE * 1e3  # the paper's fixed width and depth, mm

STUDIES: dict[str, dict] = {
    "fig4_length": dict(vary="length", values_mm=(4.0, 8.0, 12.0, 16.0, 20.0), fixed_mm=dict(width=_DEFAULT_MM, depth=_DEFAULT_MM)),
    "fig5_width": dict(vary="width", values_mm=(2.0, 3.0, 4.0, 5.0, 6.0), fixed_mm=dict(length=10.0, depth=_DEFAULT_MM)),
    "fig6_depth": dict(vary="depth", values_mm=(1.0, 2.0, 3.0, 4.0, 5.0), fixed_mm=dict(length=10.0, width=_DEFAULT_MM)),
}


@dataclasses.dataclass(frozen=True)
class SpallEffect:
    """How a spall changes the mesh stiffness over one revolution (SI units).

    Attributes:
        mean, min, max: of the spalled stiffness over the revolution, N/m.
        healthy_mean: of the healthy stiffness, N/m.
        max_loss: the largest drop K_healthy - K_spalled at one angle, N/m.
        max_relative_loss: the largest relative drop (K_h - K_s)/K_h at one angle.
        loss_extent: the pinion-angle range where the relative drop exceeds 0.1 %, rad.
    """

    mean: float
    min: float
    max: float
    healthy_mean: float
    max_loss: float
    max_relative_loss: float
    loss_extent: float


def _effect(angles, healthy, spalled) -> SpallEffect:
    rel = (healthy - spalled) / healthy
    step = float(angles[1] - angles[0])
    return SpallEffect(
        mean=float(np.mean(spalled)),
        min=float(np.min(spalled)),
        max=float(np.max(spalled)),
        healthy_mean=float(np.mean(healthy)),
        max_loss=float(np.max(healthy - spalled)),
        max_relative_loss=float(np.max(rel)),
        loss_extent=float(np.count_nonzero(rel > 1e-3) * step),
    )


@eqx.filter_jit
def _tables(pair, spalls, points_per_mesh, quadrature):
    return jax.vmap(lambda s: stiffness_table(pair, s, points_per_mesh, quadrature).values)(spalls)


def tvms_study(pair: GearPair | None = None, points_per_mesh: int = DEFAULT_POINTS_PER_MESH, quadrature: PEMQuadrature = PEMQuadrature()):
    """Figs. 4-6 of the paper as an `xarray.Dataset`.

    Returns a Dataset with coordinates `pinion_angle` (rad, one revolution) and `case`, the
    variables `stiffness_<study>` (case, pinion_angle) in N/m for each study, `healthy`
    (pinion_angle), and per case the summary numbers of `SpallEffect` (`<study>_<field>`).
    """
    import xarray as xr

    pair = GearPair() if pair is None else pair
    healthy = stiffness_table(pair, None, points_per_mesh, quadrature)
    angles = np.asarray(healthy.angles)
    k_h = np.asarray(healthy.values)
    data = {"healthy": (("pinion_angle",), k_h, {"units": "N/m", "long_name": "healthy mesh stiffness"})}
    coords = {"pinion_angle": ("pinion_angle", angles, {"units": "rad"})}
    for name, spec in STUDIES.items():
        sizes = {k: np.full(5, v * 1e-3) for k, v in spec["fixed_mm"].items()}
        sizes[spec["vary"]] = np.asarray(spec["values_mm"]) * 1e-3
        batch = Spall(jnp.asarray(sizes["length"]), jnp.asarray(sizes["width"]), jnp.asarray(sizes["depth"]))
        validate_spalls(pair, (batch,))  # eagerly: the batched call below is traced
        k = np.asarray(_tables(pair, batch, points_per_mesh, quadrature))
        dim = f"{name}_case"
        coords[dim] = (dim, np.asarray(spec["values_mm"]), {"units": "mm", "long_name": f"spall {spec['vary']}"})
        data[f"stiffness_{name}"] = ((dim, "pinion_angle"), k, {"units": "N/m"})
        effects = [_effect(angles, k_h, k[i]) for i in range(5)]
        for field in dataclasses.fields(SpallEffect):
            unit = {"loss_extent": "rad", "max_relative_loss": "1"}.get(field.name, "N/m")
            data[f"{name}_{field.name}"] = ((dim,), np.array([getattr(e, field.name) for e in effects]), {"units": unit})
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(
        title="TVMS of the spalled 22/133 pinion (paper Figs. 4-6)",
        spall_location="pinion tooth 0, centred on the pitch circle",
        points_per_mesh=points_per_mesh,
    )
    return ds


def loss_table(ds) -> list[dict]:
    """One row per case: the study, the varied size (mm), max loss (N/m and %), extent (deg)."""
    rows = []
    for name, spec in STUDIES.items():
        for i, v in enumerate(spec["values_mm"]):
            rows.append(
                {
                    "study": name,
                    "length_mm": spec["fixed_mm"].get("length", v),
                    "width_mm": spec["fixed_mm"].get("width", v),
                    "depth_mm": spec["fixed_mm"].get("depth", v),
                    "max_loss_N_per_m": float(ds[f"{name}_max_loss"][i]),
                    "max_loss_percent": 100 * float(ds[f"{name}_max_relative_loss"][i]),
                    "loss_extent_deg": math.degrees(float(ds[f"{name}_loss_extent"][i])),
                    "mean_N_per_m": float(ds[f"{name}_mean"][i]),
                }
            )
    return rows


def plot_study(ds, name: str, path: pathlib.Path) -> None:
    """PNG of one study: the full revolution and a zoom on the spalled tooth's contact."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    spec = STUDIES[name]
    deg = np.degrees(ds["pinion_angle"].values)
    k = ds[f"stiffness_{name}"].values / 1e9
    kh = ds["healthy"].values / 1e9
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4), gridspec_kw=dict(width_ratios=(1.4, 1)))
    zoom = deg < 2.2 * 360 / 22
    ax1.plot(deg, kh, color="k", lw=1.0, label="healthy")
    ax2.plot(deg[zoom], kh[zoom], color="k", lw=1.0, label="healthy")
    for i, v in enumerate(spec["values_mm"]):
        ax1.plot(deg, k[i], lw=0.8, label=f"{spec['vary']} {v:g} mm")
        ax2.plot(deg[zoom], k[i][zoom], lw=1.0)
    fixed = ", ".join(f"{a} {b:g} mm" for a, b in spec["fixed_mm"].items())
    ax1.set(xlabel="pinion angle (deg)", ylabel="mesh stiffness (1e9 N/m)", title=f"one revolution ({fixed})")
    ax2.set(xlabel="pinion angle (deg)", title="spalled tooth in mesh (tooth 0)")
    ax1.legend(fontsize=8, loc="lower right")
    for ax in (ax1, ax2):
        ax.grid(alpha=0.3)
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=120)
    finally:  # a failed write is retried elsewhere: no figure left open
        plt.close(fig)


def run_study(out, pair: GearPair | None = None, points_per_mesh: int = DEFAULT_POINTS_PER_MESH) -> list[dict]:
    """Write Figs. 4-6 (PNG), the data (netCDF) and the loss table (CSV, JSON) into `out`.

    out: a folder, or an `OutputDir` (`railgear_jax._io`): when a write fails with OSError
    this file and the following ones go to a fresh temporary folder (stderr says which; it
    is `out.path` afterwards).
    """
    from .._io import output_dir

    out = output_dir(out, "railgear-tvms-")
    ds = tvms_study(pair, points_per_mesh)
    out.write("tvms_study.nc", lambda p: ds.to_netcdf(p, engine="h5netcdf"))
    for name in STUDIES:
        out.write(f"{name}.png", lambda p, name=name: plot_study(ds, name, p))
    rows = loss_table(ds)
    keys = list(rows[0])
    lines = [",".join(keys)] + [",".join(f"{r[k]:.6g}" if isinstance(r[k], float) else str(r[k]) for k in keys) for r in rows]
    out.write("tvms_loss_table.csv", lambda p: p.write_text("\n".join(lines) + "\n"))
    out.write("tvms_loss_table.json", lambda p: p.write_text(json.dumps(rows, indent=1)))
    return rows


def one_case(spall: Spall, pair: GearPair | None = None, points_per_mesh: int = DEFAULT_POINTS_PER_MESH) -> dict:
    """The summary (SpallEffect fields, SI) and the curve of one spall over its period.

    The period is the spalled member's revolution (a gear spall repeats once per gear
    revolution, z_g mesh periods); the healthy curve is tiled onto it from one mesh period
    (the healthy stiffness is mesh-periodic).
    """
    pair = GearPair() if pair is None else pair
    healthy = stiffness_table(pair, None, points_per_mesh)
    table = stiffness_table(pair, spall, points_per_mesh)
    angles = np.asarray(table.angles)
    k = np.asarray(table.values)
    k_h = np.tile(np.asarray(healthy.values)[:points_per_mesh], k.size // points_per_mesh)
    eff = _effect(angles, k_h, k)
    return {
        **dataclasses.asdict(eff),
        "units": {"stiffness": "N/m", "pinion_angle": "rad", "loss_extent": "rad", "max_relative_loss": "1"},
        "pinion_angle": angles.tolist(),
        "stiffness": k.tolist(),
        "healthy_stiffness": k_h.tolist(),
    }
