"""A reader of USD crate (``.usdc``) files for the tests, written from the format (OpenUSD's
``pxr/usd/sdf/crateFile.cpp``, ``integerCoding.cpp``, ``tf/fastCompression.cpp``), not from
usdfracture's writer: it imports nothing from ``usdfracture`` and decompresses with the ``lz4``
package, so a writer bug cannot hide behind a matching reader bug.

It reads the bootstrap, the table of contents and the six structural sections, and every value
rep's header (arrays: where they start, their length, whether integer-coded), enough to check
the layout rules OpenUSD's own writer keeps (see ``docs/crate.md``).
"""
from __future__ import annotations

import struct
from dataclasses import dataclass, field

import lz4.block

SECTION_NAMES = ("TOKENS", "STRINGS", "FIELDS", "FIELDSETS", "PATHS", "SPECS")
#: value types whose arrays OpenUSD integer-codes (crateFile.cpp: int, uint, int64, uint64)
INT_TYPES = {3: "int", 4: "uint", 5: "int64", 6: "uint64"}
#: OpenUSD writes an int array of this many elements or more integer-coded (``MinCompressedArraySize``)
MIN_COMPRESSED_ARRAY = 16
TYPE_NAMES = {1: "bool", 3: "int", 8: "float", 9: "double", 11: "token", 17: "quatf", 20: "vec2f", 24: "vec3f",
              32: "TokenListOp", 34: "PathListOp", 41: "TokenVector", 42: "Specifier", 44: "Variability"}
SPEC_TYPES = {1: "attribute", 6: "prim", 7: "pseudoRoot", 8: "relationship", 10: "variant", 11: "variantSet"}


def decompress(data: bytes, size: int) -> bytes:
    """TfFastCompression's buffer: a chunk count byte (0: one LZ4 block follows; k: k chunks, each
    an int32 length then an LZ4 block), decompressed to at most ``size`` bytes."""
    chunks = data[0]
    if chunks == 0:
        return lz4.block.decompress(data[1:], uncompressed_size=size)
    out, p = b"", 1
    for _ in range(chunks):
        (n,) = struct.unpack_from("<i", data, p)
        out += lz4.block.decompress(data[p + 4:p + 4 + n], uncompressed_size=size - len(out))
        p += 4 + n
    return out


def decode_ints(data: bytes, n: int) -> list:
    """``Usd_IntegerCompression`` decoded (32-bit): the common delta (int32), a 2-bit code per value
    (0: the common delta, 1/2/3: an int8/int16/int32 delta follows), the deltas; values are the
    running sum of the deltas."""
    if n == 0:
        return []
    (common,) = struct.unpack_from("<i", data)
    codes_end = 4 + (2 * n + 7) // 8
    q, out, value = codes_end, [], 0
    for i in range(n):
        code = (data[4 + i // 4] >> (2 * (i % 4))) & 3
        if code == 0:
            delta = common
        else:
            fmt, size = {1: ("<b", 1), 2: ("<h", 2), 3: ("<i", 4)}[code]
            (delta,) = struct.unpack_from(fmt, data, q)
            q += size
        value = (value + delta + 2**31) % 2**32 - 2**31
        out.append(value)
    if q != len(data):
        raise ValueError(f"integer coding of {n} values: {len(data) - q} bytes left over")
    return out


def _compressed_ints(buf: bytes, p: int, n: int) -> tuple[list, int]:
    """A compressed int list at ``buf[p]``: uint64 byte size, then the TfFastCompression buffer of
    the integer coding. Returns (values, the offset after it)."""
    (size,) = struct.unpack_from("<Q", buf, p)
    raw = decompress(buf[p + 8:p + 8 + size], 4 + (2 * n + 7) // 8 + 4 * n)
    return decode_ints(raw, n), p + 8 + size


@dataclass(frozen=True)
class Rep:
    """One ``ValueRep``: type (bits 48-55), array (bit 63), inlined (bit 62), compressed (bit 61),
    payload (bits 0-47: an inline value or the file offset of the value)."""

    bits: int

    @property
    def type(self) -> int:
        return (self.bits >> 48) & 0xFF

    @property
    def array(self) -> bool:
        return bool(self.bits >> 63 & 1)

    @property
    def inlined(self) -> bool:
        return bool(self.bits >> 62 & 1)

    @property
    def compressed(self) -> bool:
        return bool(self.bits >> 61 & 1)

    @property
    def payload(self) -> int:
        return self.bits & ((1 << 48) - 1)


@dataclass
class Crate:
    """A crate file's structure. sections: {name: (start, size)} in file order; tokens [str];
    fields [(token index, Rep)]; fieldsets [field index or -1 (the end of a set)]; paths
    [(path index, element token (negative: a property), jump)] depth first; specs [(path index,
    fieldset index, spec type)]; path_strings: {path index: "/A/B.prop"}."""

    data: bytes
    version: tuple
    sections: dict
    tokens: list = field(default_factory=list)
    strings: list = field(default_factory=list)
    fields: list = field(default_factory=list)
    fieldsets: list = field(default_factory=list)
    paths: list = field(default_factory=list)
    specs: list = field(default_factory=list)
    path_strings: dict = field(default_factory=dict)

    def spec_fields(self):
        """Each spec: (path string, spec type name, {field name: Rep})."""
        for path, fieldset, spec_type in self.specs:
            out, i = {}, fieldset
            while self.fieldsets[i] != -1:
                token, value = self.fields[self.fieldsets[i]]
                out[self.tokens[token]] = value
                i += 1
            yield self.path_strings[path], SPEC_TYPES.get(spec_type, spec_type), out

    def array_header(self, rep: Rep) -> tuple[int, int]:
        """An array rep's (element count, offset of its first element or of its compressed size)."""
        if rep.payload == 0:
            return 0, 0
        (count,) = struct.unpack_from("<Q", self.data, rep.payload)
        return count, rep.payload + 8

    def int_array(self, rep: Rep) -> list:
        """An int array value (integer-coded or not)."""
        count, p = self.array_header(rep)
        if count == 0:
            return []
        if rep.compressed:
            return _compressed_ints(self.data, p, count)[0]
        return list(struct.unpack_from(f"<{count}i", self.data, p))


def read(path) -> Crate:
    """Parse the crate file at ``path`` (crate versions 0.4.0 and later: compressed sections)."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"PXR-USDC":
        raise ValueError(f"{path}: not a crate file (ident {data[:8]!r})")
    version = tuple(data[8:11])
    (toc,) = struct.unpack_from("<q", data, 16)
    (count,) = struct.unpack_from("<Q", data, toc)
    sections = {}
    for k in range(count):
        name, start, size = struct.unpack_from("<16sqq", data, toc + 8 + 32 * k)
        sections[name.rstrip(b"\0").decode()] = (start, size)
    crate = Crate(data, version, sections)
    for name in SECTION_NAMES:
        start, size = sections[name]
        end = globals()["_read_" + name.lower()](crate, start)
        if end != start + size:
            raise ValueError(f"{name}: read {end - start} bytes of a {size}-byte section")
    crate.path_strings = _path_strings(crate)
    return crate


def _read_tokens(crate, p):
    n, raw_size, size = struct.unpack_from("<QQQ", crate.data, p)
    text = decompress(crate.data[p + 24:p + 24 + size], raw_size)
    crate.tokens = text.split(b"\0")[:n]
    crate.tokens = [t.decode() for t in crate.tokens]
    if len(crate.tokens) != n or len(text) != raw_size:
        raise ValueError("TOKENS: count or size does not match")
    return p + 24 + size


def _read_strings(crate, p):
    (n,) = struct.unpack_from("<Q", crate.data, p)
    crate.strings = list(struct.unpack_from(f"<{n}I", crate.data, p + 8))
    return p + 8 + 4 * n


def _read_fields(crate, p):
    (n,) = struct.unpack_from("<Q", crate.data, p)
    tokens, p = _compressed_ints(crate.data, p + 8, n)
    (size,) = struct.unpack_from("<Q", crate.data, p)
    raw = decompress(crate.data[p + 8:p + 8 + size], 8 * n)
    crate.fields = [(t, Rep(r)) for t, r in zip(tokens, struct.unpack(f"<{n}Q", raw))]
    return p + 8 + size


def _read_fieldsets(crate, p):
    (n,) = struct.unpack_from("<Q", crate.data, p)
    values, p = _compressed_ints(crate.data, p + 8, n)
    crate.fieldsets = values  # the ends of the sets (~0) read as -1
    return p


def _read_paths(crate, p):
    total, n = struct.unpack_from("<QQ", crate.data, p)
    p += 16
    columns = []
    for _ in range(3):
        values, p = _compressed_ints(crate.data, p, n)
        columns.append(values)
    crate.paths = list(zip(*columns))
    if total != n:
        raise ValueError(f"PATHS: {total} paths, {n} in the tree")
    return p


def _read_specs(crate, p):
    (n,) = struct.unpack_from("<Q", crate.data, p)
    p += 8
    columns = []
    for _ in range(3):
        values, p = _compressed_ints(crate.data, p, n)
        columns.append(values)
    crate.specs = list(zip(*columns))
    return p


def _path_strings(crate) -> dict:
    """The path tree walked as OpenUSD's reader walks it: an entry's jump is -2 (a leaf), -1 (only
    a child, which follows), 0 (only a next sibling, which follows) or j > 0 (a child follows and
    the next sibling is j entries on)."""
    out = {}

    def walk(i, parent):
        while True:
            index, element, jump = crate.paths[i]
            if parent is None:
                here = "/"
            else:
                name = crate.tokens[abs(element)]
                if element < 0:
                    here = f"{parent}.{name}"
                elif parent == "/":
                    here = f"/{name}"
                else:
                    # a variant selection follows its prim, and a prim in a variant its selection, with no "/"
                    here = parent + name if name.startswith("{") or parent.endswith("}") else f"{parent}/{name}"
            out[index] = here
            if jump == -2:
                return
            if jump == -1:
                i, parent = i + 1, here
                continue
            if jump == 0:
                i += 1
                continue
            walk(i + 1, here)
            i += jump

    walk(0, None)
    if len(out) != len(crate.paths):
        raise ValueError(f"PATHS: the tree reached {len(out)} of {len(crate.paths)} paths")
    return out
