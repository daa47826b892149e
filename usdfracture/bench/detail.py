"""What cut-face detail (``build --noise``) costs: build time, triangles and bytes per shard
against the amplitude and the face resolution, at 50, 200 and 1 000 shards, the share of the build
that detail takes, and the preview pictures of a plain and a detailed fracture."""
from __future__ import annotations

import os
import statistics
import tempfile
import time

SIZES, QUICK_SIZES = (50, 200, 1000), (50, 200)
AMPLITUDES = (0.1, 0.25)
RESOLUTIONS = (0.1, 0.15, 0.25)


def _folder_bytes(folder: str, stem: str) -> int:
    return sum(os.path.getsize(os.path.join(folder, f)) for f in os.listdir(folder) if f.startswith(stem + "."))


def run_detail_bench(out_dir: str, *, quick: bool = False, repeat: int = 3, echo=print) -> list[dict]:
    from .. import build
    from ..usd.preview import preview
    from .report import concrete_cube, figure, save, write_csv

    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        src = concrete_cube(tmp)

        def timed(n, **noise):
            out = os.path.join(tmp, f"c{n}-{len(rows)}.usdc")
            times, summary = [], None
            for _ in range(repeat if n < 1000 else 1):
                t0 = time.perf_counter()
                summary = build(src, n, out=out, **noise)
                times.append(time.perf_counter() - t0)
            stem = os.path.splitext(os.path.basename(out))[0]
            return statistics.median(times), summary, _folder_bytes(tmp, stem)

        cases = [(n, a, 0.15) for n in (QUICK_SIZES if quick else SIZES) for a in AMPLITUDES]
        cases += [(200, 0.15, r) for r in RESOLUTIONS]
        plain = {}
        for n, amplitude, resolution in cases:
            if n not in plain:
                plain[n] = timed(n)
            t_plain, s_plain, b_plain = plain[n]
            seconds, summary, size = timed(n, noise=amplitude, noise_resolution=resolution)
            detail = summary["detail"]
            row = dict(shards=n, amplitude=amplitude, resolution=resolution, seconds=seconds, plain_seconds=t_plain,
                       detail_share=(seconds - t_plain) / seconds, triangles_per_shard=detail["triangles"] / n,
                       bytes_per_shard=size / n, plain_bytes_per_shard=b_plain / n,
                       clamped_faces=detail["clamped_faces"], cut_faces=detail["cut_faces"])
            rows.append(row)
            echo(f"  {n:5d} shards  noise {amplitude:<4g} resolution {resolution:<4g}: {seconds:6.2f} s "
                 f"(plain {t_plain:.2f} s, detail {100 * row['detail_share']:.0f} % of it), "
                 f"{row['triangles_per_shard']:.0f} triangles and {row['bytes_per_shard'] / 1e3:.0f} kB per shard, "
                 f"{detail['clamped_faces']} of {detail['cut_faces']} faces clamped")
        plain50 = build(src, 50, seed=0, out=os.path.join(tmp, "plain50.usdc"))["out"]
        rough50 = build(src, 50, seed=0, noise=0.25, out=os.path.join(tmp, "rough50.usdc"))["out"]
        preview([plain50, rough50], os.path.join(out_dir, "detail_preview.png"))
    write_csv(os.path.join(out_dir, "detail.csv"), rows)
    fig, axes = figure(10.0, 4.0, ncols=2)
    for amplitude in AMPLITUDES:
        sel = [r for r in rows if r["amplitude"] == amplitude and r["resolution"] == 0.15]
        axes[0].plot([r["shards"] for r in sel], [r["seconds"] for r in sel], "o-", label=f"noise {amplitude:g}")
    sel = sorted({r["shards"]: r for r in rows}.values(), key=lambda r: r["shards"])
    axes[0].plot([r["shards"] for r in sel], [r["plain_seconds"] for r in sel], "k--", label="no detail")
    axes[0].set(xscale="log", yscale="log", xlabel="shards", ylabel="build seconds (median)", title="cost of detail")
    sweep = [r for r in rows if r["shards"] == 200 and r["amplitude"] == 0.15]
    axes[1].plot([r["resolution"] for r in sweep], [r["triangles_per_shard"] for r in sweep], "o-", label="triangles")
    axes[1].set(xlabel="--noise-resolution (fraction of shard size)", ylabel="triangles per shard", yscale="log",
                title="200 shards, noise 0.15")
    save(fig, axes, os.path.join(out_dir, "detail.png"))
    return rows
