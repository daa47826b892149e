"""``batch``: a library of assets fractured in one run, on local worker processes or an existing
Dask cluster; resumable, one results table.

An asset is a source file with its build options. Inputs are files, folders (searched for USD and
mesh files) or manifests (``.csv`` / ``.json``: one row per asset, a ``source`` path relative to the
manifest and any build option as a column). Each output goes to ``OUTDIR/<relative folder>/<stem>.
fractured.usdc`` (as ``build`` names it), written atomically by ``build``. An output is current
when the options and the source's content hash recorded in it (``usdfracture:options``) equal the
asset's: a rerun skips current outputs, so a killed batch resumes where it stopped.

A task is a plain dict of paths and options (``build_asset`` runs one), so the same function runs
in a local worker process (``workers.WorkerPool``) or on a Dask worker, and both write the same
bytes.
"""
from __future__ import annotations

import csv
import json
import os
import time
from dataclasses import dataclass, field
from typing import Callable

from .errors import InputError

USD_EXTENSIONS = (".usda", ".usdc", ".usd", ".usdz")
MANIFEST_EXTENSIONS = (".csv", ".json")
RESULTS_NAME = "batch-results"  #: OUTDIR/batch-results.csv and .json
RESULT_FIELDS = ("asset", "status", "shards", "bonds", "seconds", "verified", "error", "out")
#: options a manifest column may set, with their types (everything else in a row is an error)
MANIFEST_OPTIONS = {"n": int, "seed": int, "prim": str, "method": str, "density": float, "flatten": bool,
                    "resolution": int, "interior_material": str, "repair": bool, "glue": bool, "strength": float,
                    "compressive_strength": float, "shear_strength": float, "min_volume": float, "time": float,
                    "variants": int, "noise": float, "noise_frequency": float, "noise_octaves": int,
                    "noise_roughness": float, "noise_resolution": float, "engine": str, "levels": int, "chunks": int,
                    "level_strength": list, "material": str, "grain_ratio": float, "grain": list, "impact": list}


@dataclass(frozen=True)
class Asset:
    """One build of a batch: ``name`` (the source's path relative to its input, "/"-separated),
    absolute ``src`` and ``out`` paths, ``n`` and the other build ``options``."""

    name: str
    src: str
    out: str
    n: int | None
    options: dict = field(default_factory=dict)

    def task(self, verify: bool = False) -> dict:
        """The picklable, JSON-able description a worker builds from."""
        return dict(name=self.name, src=self.src, out=self.out, n=self.n, options=self.options, verify=verify)


def batch(inputs: list[str], outdir: str, n: int | None = 50, *, workers: int | None = None,
          scheduler: str | None = None, force: bool = False, verify: bool = False,
          progress: Callable[[int, int], None] | None = None, **options) -> dict:
    """Build every asset of ``inputs`` into ``outdir``; returns ``{"results": [row, ...], "built",
    "skipped", "failed", "table"}`` (rows as in ``RESULT_FIELDS``, in input order).

    n and options: the build options for every asset (a manifest row overrides them); workers:
    local processes (default one per core); scheduler: a ``dask.distributed`` scheduler address
    instead of local processes; force: rebuild current outputs too; verify: run ``verify`` on each
    built output and record whether it passed; progress(done, total) after each asset.
    Bad batch input (no assets, an unreadable manifest, a bad option, two assets with one output)
    raises ``InputError`` before anything is built; a failing asset is a row, not an exception."""
    assets = find_assets(inputs, outdir, n, options)
    todo, rows = [], {}
    for asset in assets:
        recorded = None if force else current_record(asset)
        if recorded is not None:
            rows[asset.name] = _row(asset, "skipped", **recorded.get("result", {}))
        else:
            todo.append(asset)
    done = len(rows)
    if progress:
        progress(done, len(assets))
    for row in _run(todo, workers, scheduler, verify):
        rows[row["asset"]] = row
        done += 1
        if progress:
            progress(done, len(assets))
    results = [rows[a.name] for a in assets]
    table = write_results(results, outdir)
    counts = {status: sum(r["status"] == status for r in results) for status in ("built", "skipped", "failed")}
    return dict(results=results, table=table, **counts)


def find_assets(inputs: list[str], outdir: str, n: int | None, options: dict) -> list[Asset]:
    """The assets named by ``inputs`` (files, folders, manifests), each with its output under
    ``outdir`` and its options checked; ``InputError`` for anything that cannot be a batch."""
    from .options import build_options

    if not inputs:
        raise InputError("batch: give at least one input file, folder or manifest")
    build_options(n, **options)  # the shared options are checked once, with their command-line names
    outdir = os.path.abspath(outdir)
    assets = []
    for given in inputs:
        path = os.path.abspath(given)
        if os.path.isdir(path):
            found = _sources_in(path, outdir)
            if not found:
                raise InputError(f"{given}: no USD or mesh files in this folder")
            assets += [_asset(src, os.path.relpath(src, path), outdir, n, options) for src in found]
        elif not os.path.isfile(path):
            raise InputError(f"{given}: no such file or folder")
        elif path.lower().endswith(MANIFEST_EXTENSIONS):
            assets += _manifest_assets(path, outdir, n, options)
        else:
            assets.append(_asset(path, os.path.basename(path), outdir, n, options))
    seen: dict[str, str] = {}
    for a in assets:
        if a.out in seen:
            raise InputError(f"batch: {seen[a.out]} and {a.name} would both be written to {a.out}")
        seen[a.out] = a.name
    return assets


def _is_source(name: str) -> bool:
    from .usd.source import MESH_EXTENSIONS

    lower = name.lower()
    ours = ".fractured." in lower or lower.endswith((".bonds.usdc", ".bonds.usda")) or ".shards-" in lower
    return lower.endswith(USD_EXTENSIONS + MESH_EXTENSIONS) and not ours and not name.startswith(".")


def _sources_in(folder: str, outdir: str) -> list[str]:
    """Source files under ``folder`` (sorted; hidden folders, outputs and ``outdir`` left out)."""
    found = []
    for here, dirs, files in os.walk(folder):
        dirs[:] = sorted(d for d in dirs if not d.startswith(".") and os.path.join(here, d) != outdir)
        found += [os.path.join(here, f) for f in sorted(files) if _is_source(f)]
    return found


def _asset(src: str, relative: str, outdir: str, n, options: dict) -> Asset:
    from .usd.author import default_output_path

    out = os.path.join(outdir, os.path.dirname(relative), os.path.basename(default_output_path(src)))
    return Asset(relative.replace(os.sep, "/"), src, out, n, dict(options))


def _manifest_assets(path: str, outdir: str, n, options: dict) -> list[Asset]:
    """The rows of a CSV or JSON manifest as assets (sources relative to the manifest's folder)."""
    from .options import build_options

    rows = _manifest_rows(path)
    if not rows:
        raise InputError(f"{path}: the manifest lists no assets")
    base = os.path.dirname(path)
    assets = []
    for number, row in enumerate(rows, 1):
        where = f"{path}: row {number}"
        if not isinstance(row, dict) or not row.get("source"):
            raise InputError(f"{where}: every row needs a 'source' path")
        src = os.path.normpath(os.path.join(base, str(row["source"])))
        if not os.path.isfile(src):
            raise InputError(f"{where}: source {row['source']} does not exist")
        unknown = sorted(set(row) - set(MANIFEST_OPTIONS) - {"source"})
        if unknown:
            raise InputError(f"{where}: unknown column(s) {', '.join(unknown)} (options: {', '.join(MANIFEST_OPTIONS)})")
        own = {k: _typed(where, k, v) for k, v in row.items() if k != "source" and v not in ("", None)}
        asset_n = own.pop("n", n)
        merged = {**options, **own}
        try:
            build_options(asset_n, **merged)
        except InputError as e:
            raise InputError(f"{where}: {e}") from None
        relative = os.path.relpath(src, base)
        if relative.startswith(os.pardir):
            relative = os.path.basename(src)
        assets.append(_asset(src, relative, outdir, asset_n, merged))
    return assets


def _manifest_rows(path: str) -> list:
    try:
        # utf-8-sig: spreadsheets (Excel's "CSV UTF-8") start the file with a byte-order mark
        with open(path, newline="", encoding="utf-8-sig") as f:
            if path.lower().endswith(".json"):
                rows = json.load(f)
                if not isinstance(rows, list):
                    raise InputError(f"{path}: a JSON manifest is a list of objects, one per asset")
                return rows
            return list(csv.DictReader(f))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, csv.Error) as e:
        raise InputError(f"{path}: cannot read the manifest ({e})") from None


def _typed(where: str, name: str, value):
    """A manifest cell as its option's type (CSV cells are text; JSON values are checked)."""
    kind = MANIFEST_OPTIONS[name]
    if kind is list:  # numbers: "2e5,1e6" (or ";"-separated) in a CSV cell, a list in JSON
        items = value.replace(";", ",").split(",") if isinstance(value, str) else value
        try:
            return [float(v) for v in items]
        except (TypeError, ValueError):
            raise InputError(f"{where}: {name} must be numbers separated by commas, got {value!r}") from None
    if isinstance(value, str) and kind is not str:
        text = value.strip().lower()
        try:
            if kind is bool:
                if text not in ("true", "false", "1", "0", "yes", "no"):
                    raise ValueError
                return text in ("true", "1", "yes")
            return kind(float(text)) if kind is int and float(text).is_integer() else kind(text)
        except ValueError:
            raise InputError(f"{where}: {name} must be {kind.__name__}, got {value!r}") from None
    return value


def current_record(asset: Asset) -> dict | None:
    """What ``asset.out`` records (``recorded_build``) when it records this asset's options and
    source content (the output is current), else None."""
    from .build import recorded_inputs
    from .options import build_options

    recorded = recorded_build(asset.out)
    if recorded is None:
        return None
    wanted = recorded_inputs(build_options(asset.n, **asset.options), asset.src)
    return recorded if {k: v for k, v in recorded.items() if k != "result"} == wanted else None


def recorded_build(out: str) -> dict | None:
    """The options (with ``source_sha256``) recorded in an output, None if there is none or it
    cannot be read."""
    from pxr import Sdf

    if not os.path.isfile(out):
        return None
    try:
        layer = Sdf.Layer.OpenAsAnonymous(out)
    except Exception:  # a file that is not a readable layer is not current
        return None
    if layer is None:
        return None
    found = []

    def visit(path):
        if path.IsPropertyPath() and path.name == "usdfracture:options":
            found.append(layer.GetAttributeAtPath(path).default)

    layer.Traverse(layer.pseudoRoot.path, visit)
    if len(found) != 1:
        return None
    try:
        return json.loads(found[0])
    except (TypeError, ValueError):
        return None


def _row(asset: Asset, status: str, **values) -> dict:
    row = dict.fromkeys(RESULT_FIELDS, "")
    row.update(asset=asset.name, status=status, out=asset.out, **values)
    return row


def build_asset(task: dict) -> dict:
    """Build one asset (a ``Asset.task`` dict) and return its results row; an error is the row's
    one-line ``error``, never an exception. Runs in a worker process or on a Dask worker."""
    from .build import build
    from .errors import UsdFractureError

    asset = Asset(task["name"], task["src"], task["out"], task["n"], task["options"])
    start = time.perf_counter()
    try:
        os.makedirs(os.path.dirname(asset.out), exist_ok=True)
        summary = build(asset.src, asset.n, out=asset.out, **asset.options)
        row = _row(asset, "built", shards=summary["shards"], bonds=summary["bonds"])
        if task.get("verify"):
            from .bullet.verify import verify

            report = verify(asset.out)
            row["verified"] = bool(report["ok"])
            if not report["ok"]:
                failed = [c["name"] for c in report["checks"] if not c["ok"]]
                row.update(status="failed", error=f"verify failed: {', '.join(failed)}")
    except UsdFractureError as e:
        row = _row(asset, "failed", error=str(e).splitlines()[0])
    except Exception as e:  # anything else is this asset's failure too, never the batch's
        row = _row(asset, "failed", error=f"{type(e).__name__}: {e}".splitlines()[0])
    row["seconds"] = round(time.perf_counter() - start, 3)
    return row


def _run(assets: list[Asset], workers: int | None, scheduler: str | None, verify: bool):
    """Rows of the built ``assets`` as they finish (any order)."""
    if not assets:
        return
    tasks = [a.task(verify) for a in assets]
    if scheduler:
        yield from _run_dask(tasks, scheduler)
        return
    from concurrent.futures import as_completed

    from .usd.workers import WorkerError, WorkerPool

    from .geometry.threads import cores

    count = workers or cores()
    with WorkerPool(min(count, len(tasks))) as pool:
        futures = {pool.submit(build_asset, t): t for t in tasks}
        for future in as_completed(futures):
            try:
                yield future.result()
            except WorkerError as e:  # the worker process died (a crash in a native library)
                task = futures[future]
                yield _row(Asset(task["name"], task["src"], task["out"], task["n"]), "failed",
                           error=str(e).strip().splitlines()[-1])


def _run_dask(tasks: list[dict], scheduler: str):
    """The same tasks on an existing ``dask.distributed`` scheduler at ``scheduler``."""
    from distributed import Client, as_completed

    with Client(scheduler) as client:
        futures = client.map(build_asset, tasks, pure=False, key=[f"usdfracture-{t['name']}" for t in tasks])
        by_key = {f.key: t for f, t in zip(futures, tasks)}
        for future in as_completed(futures):
            try:
                yield future.result()
            except Exception as e:  # a worker lost or killed: the asset fails, the batch goes on
                task = by_key[future.key]
                yield _row(Asset(task["name"], task["src"], task["out"], task["n"]), "failed",
                           error=f"dask: {type(e).__name__}: {e}".splitlines()[0])


def write_results(rows: list[dict], outdir: str) -> str:
    """Write ``rows`` as ``OUTDIR/batch-results.csv`` and ``.json`` (each atomically); returns the CSV path."""
    os.makedirs(outdir, exist_ok=True)
    base = os.path.join(outdir, RESULTS_NAME)
    for ext in (".csv", ".json"):
        tmp = f"{base}{ext}.tmp-{os.getpid()}"
        with open(tmp, "w", newline="") as f:
            if ext == ".json":
                json.dump(rows, f, indent=1)
            else:
                writer = csv.DictWriter(f, RESULT_FIELDS)
                writer.writeheader()
                writer.writerows(rows)
        os.replace(tmp, base + ext)
    return base + ".csv"
