"""Writing layers safely: atomically (a temporary folder beside the output, then a rename), the
leftovers of killed runs removed, flattened and packaged outputs byte for byte the same each run."""
from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Callable

from ..errors import InputError

TEMP_PREFIX = ".usdfracture-"  #: temporary folders beside an output: ``.usdfracture-<pid>-<random>``


_ACTIVE: set = set()  #: this process's staging folders that exist now (``remove_active_staging``)


def remove_active_staging() -> None:
    """Remove every staging folder this process has open (a worker told to stop at once: its saves
    will not finish, so what they staged goes)."""
    import shutil

    for folder in list(_ACTIVE):
        shutil.rmtree(folder, ignore_errors=True)


@contextmanager
def staging(out: str):
    """A temporary folder beside ``out`` (``TEMP_PREFIX<pid>-<random>``) for the files of one save,
    removed on exit; the leftovers of killed runs in that folder are removed first."""
    import secrets
    import shutil

    folder = os.path.dirname(os.path.abspath(out))
    remove_stale_temporaries(folder)
    tmp_dir = None
    try:
        while tmp_dir is None:
            # named before it is made, so that a signal the moment it exists (SIGTERM raises
            # cli.Terminated wherever the process is) still finds it to remove
            tmp_dir = os.path.join(folder, f"{TEMP_PREFIX}{os.getpid()}-{secrets.token_hex(6)}")
            _ACTIVE.add(tmp_dir)
            try:
                os.mkdir(tmp_dir, 0o700)
            except FileExistsError:  # another save's (a 2^-48 chance): not ours to remove
                _ACTIVE.discard(tmp_dir)
                tmp_dir = None
            except OSError as e:
                _ACTIVE.discard(tmp_dir)
                tmp_dir = None
                raise InputError(f"-o {out}: cannot write in {folder} ({e.strerror})") from None
        yield tmp_dir
    finally:
        if tmp_dir is not None:
            shutil.rmtree(tmp_dir, ignore_errors=True)
            _ACTIVE.discard(tmp_dir)


def save_layer(layer, out: str, self_contained: bool = False, staged: tuple = (), tmp_dir: str | None = None,
               ready: Callable[[], None] | None = None) -> None:
    """Export atomically: into a temporary folder beside ``out``, then rename over it (a failed or
    interrupted save leaves the old output as it was, and no temporary folder: what a killed run
    left is removed by the next save into that folder).

    staged: names of layers written into ``tmp_dir`` (a ``staging`` folder; None: a folder of its
    own) that go beside ``out`` (``layer`` sublayers them by those names); ready: returns once they
    are all written, called while OpenUSD saves the layer (which releases the GIL). self_contained:
    the layer stack (staged layers included) flattened into one layer, and for ``.usdz`` packaged;
    both byte for byte the same on every run."""
    if tmp_dir is None:
        with staging(out) as tmp:
            return save_layer(layer, out, self_contained, staged, tmp, ready)
    from concurrent.futures import ThreadPoolExecutor

    folder = os.path.dirname(os.path.abspath(out))
    base, ext = os.path.splitext(os.path.basename(out))
    target = os.path.join(tmp_dir, base + ext)
    beside = list(staged)
    if self_contained:
        if ready is not None:
            ready()
        if layer.subLayerPaths:
            layer.subLayerPaths = [os.path.join(tmp_dir, p) if p in beside else p for p in layer.subLayerPaths]
            layer = _canonical(_flattened(layer))
        beside = []
        if ext.lower() == ".usdz":
            _package(layer, os.path.join(tmp_dir, f"{base}.usdc"), target, out)
        elif not layer.Export(target):
            raise InputError(f"-o {out}: could not write the layer")
    else:
        with ThreadPoolExecutor(1) as pool:
            saved = pool.submit(layer.Export, target)
            if ready is not None:
                ready()
            if not saved.result():
                raise InputError(f"-o {out}: could not write the layer")
    for name in beside:  # the layers the output sublayers go first
        os.replace(os.path.join(tmp_dir, name), os.path.join(folder, name))
    os.replace(target, out)


def _flattened(layer):
    from pxr import Usd, UsdUtils

    return UsdUtils.FlattenLayerStack(Usd.Stage.Open(layer))


def _canonical(layer):
    """The same layer rebuilt from its text: its specs in text order, so the crate file it writes
    is the same bytes on every run (a flattened layer's insertion order is not)."""
    from pxr import Sdf

    text = layer.ExportToString()
    out = Sdf.Layer.CreateAnonymous(".usda")
    out.ImportFromString(text)
    return out


ZIP_TIME = 315532800  #: 1980-01-01, the zip format's first date: the packaged layer's fixed file time


def _package(layer, inner: str, target: str, out: str) -> None:
    """A ``.usdz`` of the one layer: written as crate, its file time fixed (zip entries carry it)."""
    from pxr import UsdUtils

    if not layer.Export(inner):
        raise InputError(f"-o {out}: could not write the layer")
    os.utime(inner, (ZIP_TIME, ZIP_TIME))
    if not UsdUtils.CreateNewUsdzPackage(inner, target):
        raise InputError(f"-o {out}: could not write the usdz package")


def remove_stale_temporaries(folder: str) -> None:
    """Remove the temporary folders of saves into ``folder`` whose process is gone (killed mid-save)."""
    import shutil

    try:
        names = os.listdir(folder)
    except OSError:
        return
    for name in names:
        if not name.startswith(TEMP_PREFIX):
            continue
        pid = name[len(TEMP_PREFIX):].split("-", 1)[0]
        if pid.isdigit() and not _alive(int(pid)):
            shutil.rmtree(os.path.join(folder, name), ignore_errors=True)


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs (a zombie, killed but not yet reaped, does not)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):  # no /proc (macOS): the signal said it exists
        return True
