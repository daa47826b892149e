"""The crate writer's layout rules, read with a reader of the tests' own (``cratefile``, written
from the format, not from the writer), on the golden builds' layers and on the copies OpenUSD
writes of the same specs: alignment, the integer coding threshold, one copy of each field and
field set, and the bytes the layers take against OpenUSD's own."""
from __future__ import annotations

import os

import numpy as np
import pytest
from cratebuilds import CASES, CRATE_LAYERS, EXAMPLE, build_case

import cratefile

LAYERS = [(name, suffix) for name in CASES for suffix in CRATE_LAYERS]
FLOAT_ARRAYS = {20, 24}  # vec2f, vec3f: the array types usdfracture writes besides int


def _openusd_copy(path, folder):
    """OpenUSD's own crate of the same specs."""
    from pxr import Sdf

    copy = folder / f"openusd-{os.path.basename(path)}"
    assert Sdf.Layer.FindOrOpen(str(path)).Export(str(copy))
    return copy


def _arrays(crate):
    """Every array value of the layer: [(spec path, field, Rep, element count)]."""
    return [(path, name, rep, crate.array_header(rep)[0]) for path, _, fields in crate.spec_fields()
            for name, rep in fields.items() if rep.array]


@pytest.fixture(scope="module")
def layers(tmp_path_factory):
    """{(case, suffix): (ours, OpenUSD's copy)} of the golden builds, written now."""
    folder = tmp_path_factory.mktemp("layers")
    built = {name: build_case(name, folder) for name in CASES}
    return {(name, suffix): (built[name][suffix], _openusd_copy(built[name][suffix], folder)) for name, suffix in LAYERS}


@pytest.mark.parametrize("key", LAYERS, ids=lambda k: k[0] + k[1])
@pytest.mark.parametrize("writer", ["usdfracture", "openusd"])
def test_bootstrap_and_sections(layers, key, writer):
    """88-byte bootstrap, version 0.8.0, the six sections back to back after the values, then the
    table of contents, which ends the file."""
    path = layers[key][writer == "openusd"]
    crate = cratefile.read(path)
    assert crate.version == (0, 8, 0)
    sections = list(crate.sections.items())
    assert [name for name, _ in sections] == list(cratefile.SECTION_NAMES)
    for (_, (start, size)), (_, (following, _)) in zip(sections, sections[1:]):
        assert start + size == following
    (toc,) = np.frombuffer(crate.data[16:24], "<i8")
    assert sections[-1][1][0] + sections[-1][1][1] == toc and toc + 8 + 32 * 6 == len(crate.data)
    assert crate.data[24:88] == bytes(64)


@pytest.mark.parametrize("key", LAYERS, ids=lambda k: k[0] + k[1])
def test_arrays_aligned_and_int_arrays_coded(layers, key):
    """Arrays written as they are start on 8 bytes (OpenUSD maps them in place from there); int
    arrays of 16 elements or more are integer-coded, shorter ones are not, as OpenUSD writes
    them (checked on its own copy too, which aligns its float vector arrays)."""
    ours, theirs = (cratefile.read(p) for p in layers[key])
    for crate, aligned_types in ((ours, None), (theirs, FLOAT_ARRAYS)):
        arrays = _arrays(crate)
        for path, name, rep, count in arrays:
            if count and not rep.compressed and (aligned_types is None or rep.type in aligned_types):
                assert rep.payload % 8 == 0, (path, name, rep.payload)
            if rep.type in cratefile.INT_TYPES:
                assert rep.compressed == (count >= cratefile.MIN_COMPRESSED_ARRAY), (path, name, count)
            else:
                assert not rep.compressed, (path, name)
    if key[1] == ".shards-0001.usdc":  # both kinds of int array are met
        counts = [count for _, _, rep, count in _arrays(ours) if rep.type == 3]
        assert min(counts) < cratefile.MIN_COMPRESSED_ARRAY <= max(counts)


@pytest.mark.parametrize("key", [k for k in LAYERS if k[1] == ".shards-0001.usdc"], ids=lambda k: k[0])
def test_int_arrays_read_back_as_openusd_reads_them(layers, key):
    from pxr import Sdf

    crate = cratefile.read(layers[key][0])
    layer = Sdf.Layer.FindOrOpen(str(layers[key][0]))
    arrays = [(path, rep) for path, name, rep, count in _arrays(crate) if name == "default" and rep.type == 3]
    assert len(arrays) > 20
    for path, rep in arrays:
        assert crate.int_array(rep) == list(layer.GetAttributeAtPath(path).default), path


@pytest.mark.parametrize("key", LAYERS, ids=lambda k: k[0] + k[1])
def test_specs_paths_and_fields_once_each(layers, key):
    """The path tree holds every spec's path (read by the jump codes); each field (name, value)
    and each field set is written once, as OpenUSD writes them."""
    from pxr import Sdf

    ours, theirs = (cratefile.read(p) for p in layers[key])
    layer = Sdf.Layer.FindOrOpen(str(layers[key][0]))
    seen = []
    layer.Traverse("/", lambda p: seen.append(str(p)) if not p.IsTargetPath() else None)
    for crate in (ours, theirs):
        paths = {path for path, _, _ in crate.spec_fields()}
        assert paths == set(seen)
        assert len(set(crate.fields)) == len(crate.fields)
        sets = [tuple(s) for s in _split(crate.fieldsets)]
        assert len(set(sets)) == len(sets)
    assert len(ours.specs) == len(theirs.specs)


def _split(fieldsets):
    run = []
    for index in fieldsets:
        if index == -1:
            yield run
            run = []
        else:
            run.append(index)


def test_layers_take_about_the_bytes_openusd_writes(tmp_path):
    """1 000 glued shards: the joints layer at most 1.2x the bytes of OpenUSD's own crate of the
    same specs (it was 2.8x with LZ4 blocks of literals and a copy of every field per spec), the
    shard layer at most 1.1x."""
    import usdfracture as uf

    out = tmp_path / "c.usdc"
    uf.build(str(EXAMPLE), 1000, out=str(out), seed=0)
    for suffix, bound in ((".bonds.usdc", 1.2), (".shards-0001.usdc", 1.1)):
        ours = tmp_path / f"c.usdc{suffix}"
        ratio = ours.stat().st_size / _openusd_copy(ours, tmp_path).stat().st_size
        assert ratio <= bound, (suffix, ratio)
