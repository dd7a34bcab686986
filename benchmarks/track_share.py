"""How much of the track's share in one housing's TSA the same bogie's other housing can cancel.

    python benchmarks/track_share.py [--speed 60] [--length 12] [--duration 1.0] [--segment 1024]

On FRA class 6 the track's response fills the band of the spall's signature (pinion orders
2-12) with non-synchronous content: the record's TSA noise sigma_k rises far above the
smooth track's, and with it every estimate's bound. The other wheelset of the same bogie
runs over the same rail (2 l_w / v later); its housing measures the track's share. This
study predicts housing 1's signal from housing 2's (vertical and longitudinal, advanced by
2 l_w / v) by a multiple-input Wiener filter estimated from the record itself (Welch cross
spectra, Hann segments of `--segment` samples, 50 % overlap, below 900 Hz: the mesh line
is left alone), and prints, per channel of housing 1 and order 2-12:
  * sigma_k of the smooth record, of the FRA 6 record, and of the FRA 6 record after
    cancellation;
  * the spall's signature |A_k(spalled) - A_k(healthy)| / sigma_k (the same track, noise and
    nuisance with and without the spall), summed in quadrature: the signal-to-noise ratio
    the features have left.
The housings of the other bogie lie 12.6-14.8 m behind (0.76-0.89 s at 60 km/h): a 1 s
record overlaps them too little to use.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from _machine import cpu_name

CHANNELS = ("gearbox_acc_z", "gearbox_acc_x")
F_MAX = 900.0


def cancel(ds, positions, fs, segment, np):
    """{channel: (housing 1 raw, housing 1 minus its Wiener prediction from housing 2)}."""
    v = float(ds.speed.mean())
    lag = int(round((positions[0] - positions[1]) / v * fs))
    X = {c: ds[c].transpose("time", "wheelset").values for c in CHANNELS}
    m = X[CHANNELS[0]].shape[0] - lag
    R = np.stack([X[c][lag : lag + m, 1] for c in CHANNELS])  # housing 2, advanced
    w = np.hanning(segment)
    starts = range(0, m - segment + 1, segment // 2)
    f = np.fft.rfftfreq(segment, 1 / fs)
    Rf = np.array([[np.fft.rfft(w * r[s : s + segment]) for s in starts] for r in R])
    Sxx = np.einsum("isf,jsf->fij", Rf, Rf.conj())
    fN = np.fft.rfftfreq(m, 1 / fs)
    out = {}
    for c in CHANNELS:
        y = X[c][:m, 0]
        Y = np.array([np.fft.rfft(w * y[s : s + segment]) for s in starts])
        Sxy = np.einsum("isf,sf->fi", Rf, Y.conj())
        H = np.linalg.solve(Sxx, Sxy[..., None])[..., 0]
        H[f > F_MAX] = 0.0
        Hn = np.stack([np.interp(fN, f, H[:, i].real) + 1j * np.interp(fN, f, H[:, i].imag) for i in range(len(R))])
        pred = np.fft.irfft(np.sum(Hn.conj() * np.fft.rfft(R, axis=1), axis=0), n=m)
        out[c] = (y, y - pred)
    return out, m


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed", type=float, default=60.0, help="km/h")
    ap.add_argument("--length", type=float, default=12.0, help="mm")
    ap.add_argument("--duration", type=float, default=1.0, help="s")
    ap.add_argument("--segment", type=int, default=1024)
    args = ap.parse_args()

    import jax

    jax.config.update("jax_enable_x64", True)
    import jax.numpy as jnp
    import numpy as np

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests" / "identification"))
    from test_identify import simulate_record  # the one place that makes synthetic records

    from railgear_jax import Vehicle
    from railgear_jax.simulation import DEFAULT_POINTS_PER_MESH, DEFAULT_STEP
    from railgear_jax.identification import _features as F
    from railgear_jax.identification import _identify as I

    print(f"CPU: {cpu_name()}; {args.speed:g} km/h, {args.length:g} mm, {args.duration:g} s records, 10 % noise")
    recs = {
        name: simulate_record(args.speed, L, seed=52, duration=args.duration, track=tr)[0]
        for name, L, tr in (("smooth", args.length, None), ("smooth healthy", 0.0, None),
                            ("fra6", args.length, "fra6"), ("fra6 healthy", 0.0, "fra6"))
    }
    veh = Vehicle()
    cfg, _, info = I._prepare(recs["fra6"], veh, 1, ("length",), I.NUISANCE, None, None, None, None, 1, DEFAULT_STEP, DEFAULT_POINTS_PER_MESH)
    orders = np.asarray(cfg.orders)
    band = (orders >= 2) & (orders <= 12)
    fs = 1.0 / (cfg.n_sub * cfg.dt)
    stats = {}
    for name, ds in recs.items():
        sig, m = cancel(ds, np.asarray(veh.wheelset_positions), fs, args.segment, np)
        angle = 2 * math.pi * info["shaft"] * np.arange(m) / fs
        n_revs = int(angle[-1] // (2 * math.pi)) - 1
        for c, (raw, clean) in sig.items():
            for tag, x in (("raw", raw), ("cancelled", clean)):
                a, s = F.tsa_statistics(jnp.asarray(x), jnp.asarray(angle), n_revs, orders)
                stats[name, c, tag] = (np.asarray(a)[band], np.asarray(s)[band])
    print(f"orders {orders[band].tolist()}")
    for c in CHANNELS:
        print(c)
        for track, tag in (("smooth", "raw"), ("fra6", "raw"), ("fra6", "cancelled")):
            a1, s1 = stats[track, c, tag]
            a0, _ = stats[track + " healthy", c, tag]
            snr = np.abs(a1 - a0) / s1
            print(f"  {track} ({tag}): sigma {np.round(s1, 3).tolist()}")
            print(f"    spall signature / sigma {np.round(snr, 2).tolist()} (in quadrature {math.sqrt(np.sum(snr**2)):.2f})")


if __name__ == "__main__":
    main()
