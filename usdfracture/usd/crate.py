"""USD crate (``.usdc``) layers written from numpy arrays, for layers of very many similar specs.

OpenUSD's own route, one ``Sdf.AttributeSpec`` per property and then ``Layer.Export``, costs a
Python call per spec and as much again in the crate writer, seconds for the ~200 000 specs of
10 000 shards (docs/benchmarks.md). Here a whole column of specs (one property of every shard)
is one set of array operations, and the file is laid out as OpenUSD's reader expects:

- an 88-byte bootstrap (``PXR-USDC``, the version, the offset of the table of contents);
- the values, each found by a 64-bit ``ValueRep`` (type, flags, payload): small values inline
  in the payload, the rest at the file offset the payload holds (arrays: a uint64 count, then
  the elements: 8-byte aligned as they are, or int arrays of ``MIN_COMPRESSED`` or more
  integer-coded, as OpenUSD writes them);
- the structural sections: tokens, strings, fields (token, value rep), field sets (runs of
  field indices ended by ~0), the path tree (depth first: path index, element token, jump)
  and the specs (path index, field set, spec type); integer lists use OpenUSD's integer
  coding (deltas, 2-bit size codes), and each compressed buffer is one LZ4 block of literals.

The layout follows ``pxr/usd/usd/crateFile.cpp`` (crate version 0.8.0, the version OpenUSD's own
writer produces; read back by usd-core 24.3 and 26.11, checked). ``tests/test_crate.py`` holds every layer this module writes to the one
OpenUSD writes from the same specs.
"""
from __future__ import annotations

import struct

import numpy as np

VERSION = (0, 8, 0)

# value types (crateDataTypes.h)
BOOL, INT, FLOAT, DOUBLE, TOKEN, QUATF, VEC2F, VEC3F = 1, 3, 8, 9, 11, 17, 20, 24
TOKEN_LIST_OP, PATH_LIST_OP, TOKEN_VECTOR, SPECIFIER, VARIABILITY = 32, 34, 41, 42, 44
# spec types (SdfSpecType)
ATTRIBUTE, PRIM, PSEUDO_ROOT, RELATIONSHIP, VARIANT, VARIANT_SET = 1, 6, 7, 8, 10, 11
# SdfSpecifier, SdfVariability
DEF = 0
UNIFORM = 1

_ARRAY, _INLINED, _COMPRESSED = 1 << 63, 1 << 62, 1 << 61
MIN_COMPRESSED = 16  #: int arrays this long or longer are integer-coded (OpenUSD's threshold)
_NO_FIELD = 0xFFFFFFFF  # ends a field set
_SECTIONS = ("TOKENS", "STRINGS", "FIELDS", "FIELDSETS", "PATHS", "SPECS")
_BOOTSTRAP_SIZE = 88
_ELEMENT_TYPES = {VEC3F: np.float32, VEC2F: np.float32, INT: np.int32}
_ELEMENT_WIDTHS = {VEC3F: 3, VEC2F: 2, INT: 1}


def rep(value_type: int, payload: int, *, inlined: bool = False, array: bool = False) -> int:
    """A ``ValueRep``: type in bits 48-55, inlined bit 62, array bit 63, payload in bits 0-47."""
    return (_ARRAY if array else 0) | (_INLINED if inlined else 0) | (value_type << 48) | payload


def inline_floats(values: np.ndarray) -> np.ndarray:
    """(k,) float values -> (k,) uint64 inline ``float`` reps (the payload is the float32's bits)."""
    bits = np.ascontiguousarray(values, np.float32).view(np.uint32).astype(np.uint64)
    return bits | np.uint64(rep(FLOAT, 0, inlined=True))


def lz4_literals(data: bytes) -> bytes:
    """``data`` as TfFastCompression output: a zero byte (one chunk), then one LZ4 block that is a
    single run of literals (valid LZ4 that any decoder reads; it does not shrink the data)."""
    n = len(data)
    if n < 15:
        token = bytes([n << 4])
    else:
        q, r = divmod(n - 15, 255)
        token = b"\xf0" + b"\xff" * q + bytes([r])
    return b"\0" + token + data


def encode_ints(values: np.ndarray) -> bytes:
    """OpenUSD's integer coding of one list of 32-bit integers (``Usd_IntegerCompression``),
    compressed (``coded_runs`` of a single run)."""
    if len(values) == 0:
        return lz4_literals(b"")
    data, _ = coded_runs(values, np.array([0, len(values)]))
    return data.tobytes()


def coded_runs(values: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenUSD's integer coding (``Usd_IntegerCompression``) of each non-empty run
    ``values[starts[i]:starts[i+1]]`` of 32-bit integers (the low 32 bits of each value), each
    compressed as ``lz4_literals``, all k at once: (the blocks back to back, uint8; where each
    starts in them (k + 1,)). A block: the run's deltas from the previous value (the first from
    0), a common delta (int32: the most frequent int8 delta, ties to the largest; OpenUSD takes
    the most frequent of all, but any value decodes), a 2-bit code per delta (common, int8,
    int16, int32; four to a byte, the first in the low bits), then the other deltas at those
    sizes, little-endian."""
    as32 = np.asarray(values).astype(np.uint32).view(np.int32)
    starts = np.asarray(starts, np.int64)
    n = np.diff(starts)
    k = len(n)
    run_of = np.repeat(np.arange(k), n)
    deltas = np.empty(len(as32), np.int32)
    np.subtract(as32[1:], as32[:-1], out=deltas[1:])  # wraps as the C++ int32 arithmetic does
    deltas[starts[:-1]] = as32[starts[:-1]]
    byte_range = (deltas + 128).view(np.uint32) < 256
    tally = np.bincount(run_of[byte_range] * 256 + (deltas[byte_range] + 128).view(np.uint32),
                        minlength=k * 256).reshape(k, 256)
    common = (255 - np.argmax(tally[:, ::-1], axis=1) - 128).astype(np.int32)
    common[tally.max(axis=1) == 0] = 0
    codes = np.where((deltas + 32768).view(np.uint32) < 65536, np.uint8(2), np.uint8(3))
    codes[byte_range] = 1
    codes[deltas == common[run_of]] = 0
    sizes = np.array([0, 1, 2, 4], np.uint8)[codes]
    # the codes, each run padded to whole bytes, four to a byte; the deltas' bytes, in order
    padded = n + (-n % 4)
    four = np.zeros(int(padded.sum()), np.uint8)
    four[np.arange(len(codes)) + np.repeat(np.cumsum(padded) - padded - starts[:-1], n)] = codes
    four = four.reshape(-1, 4)
    packed = four[:, 0] | (four[:, 1] << 2) | (four[:, 2] << 4) | (four[:, 3] << 6)
    little = deltas.astype("<i4").view(np.uint8).reshape(-1, 4)
    vints = little[np.arange(4, dtype=np.uint8) < sizes[:, None]]
    code_bytes = padded // 4
    vint_bytes = np.add.reduceat(sizes.astype(np.int64), starts[:-1])
    encoded = 4 + code_bytes + vint_bytes  # each coding's length
    extra = np.where(encoded < 15, 0, 1 + (encoded - 15) // 255)  # the literal length's extra bytes
    block = np.zeros(k + 1, np.int64)
    np.cumsum(2 + extra + encoded, out=block[1:])
    # each block's head: lz4_literals' zero byte, token and length bytes, then the common delta
    head_start = np.zeros(k + 1, np.int64)
    np.cumsum(6 + extra, out=head_start[1:])
    heads = np.zeros(int(head_start[-1]), np.uint8)
    at = head_start[:-1]
    heads[at + 1] = np.where(encoded < 15, encoded << 4, 0xF0)
    heads[_runs(at + 2, np.maximum(extra - 1, 0))] = 0xFF  # bytes of 255, then the remainder
    has_extra = extra > 0
    heads[(at + 1 + extra)[has_extra]] = ((encoded - 15) % 255)[has_extra]
    heads[((at + 2 + extra)[:, None] + np.arange(4)).reshape(-1)] = common.astype("<i4").view(np.uint8)
    code_at, vint_at = np.cumsum(code_bytes) - code_bytes, np.cumsum(vint_bytes) - vint_bytes
    pieces = []
    for h0, h1, c0, c1, v0, v1 in zip(at.tolist(), head_start[1:].tolist(), code_at.tolist(),
                                      (code_at + code_bytes).tolist(), vint_at.tolist(), (vint_at + vint_bytes).tolist()):
        pieces += (heads[h0:h1], packed[c0:c1], vints[v0:v1])
    return np.concatenate(pieces), block


def _runs(firsts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The positions ``firsts[i] + arange(lengths[i])`` for every i, concatenated."""
    lengths = np.asarray(lengths, np.int64)
    offsets = np.cumsum(lengths) - lengths
    return np.repeat(np.asarray(firsts, np.int64) - offsets, lengths) + np.arange(int(lengths.sum()))


def segments(starts: np.ndarray, members: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rows ``starts[i]:starts[i+1]`` of each i in ``members``, concatenated: (rows (r,), where
    each member's rows start in them (len(members) + 1,))."""
    starts, members = np.asarray(starts, np.int64), np.asarray(members, np.int64)
    lengths = starts[members + 1] - starts[members]
    run = np.zeros(len(members) + 1, np.int64)
    np.cumsum(lengths, out=run[1:])
    return _runs(starts[members], lengths), run


def _compressed(values: np.ndarray) -> bytes:
    """A compressed integer list as the structural sections hold it: uint64 byte size, bytes."""
    data = encode_ints(values)
    return struct.pack("<Q", len(data)) + data


class CrateWriter:
    """A crate layer built up in memory and written by ``save``.

    Paths are nodes of a tree (``node``/``nodes``; node 0 is the absolute root). Values go
    into the file's data as they are added and come back as reps; specs are a node, a spec
    type and its fields (name, rep); a field set is one spec's fields, in order."""

    def __init__(self):
        self._tokens: list[str] = []
        self._token_index: dict[str, int] = {}
        self.token(";-)")  # index 0 is no property name (the path table negates property tokens)
        self._data: list[bytes] = []
        self._size = _BOOTSTRAP_SIZE  # the file offset the next value goes at
        self._field_tokens: list[np.ndarray] = []
        self._field_reps: list[np.ndarray] = []
        self._field_count = 0
        self._field_index: dict[tuple, int] = {}
        self._fieldsets: list[np.ndarray] = []
        self._fieldset_size = 0
        self._specs: list[tuple] = []  # (path nodes, field set indices, spec type) arrays
        self._parents: list[np.ndarray] = [np.array([-1], np.int64)]
        self._elements: list[np.ndarray] = [np.array([self.token("")], np.int64)]
        self._node_count = 1
        self._static_children: dict[int, list[int]] = {0: []}
        self._blocks: dict[int, list[tuple[int, int]]] = {}  # parent node -> [(first node, count)]
        self._value_cache: dict = {}
        self._path_nodes: dict = {"/": 0}

    # tokens and paths

    def token(self, text: str) -> int:
        """The index of token ``text``, added when new."""
        index = self._token_index.get(text)
        if index is None:
            index = self._token_index[text] = len(self._tokens)
            self._tokens.append(text)
        return index

    def tokens(self, texts) -> np.ndarray:
        """(k,) token indices of ``texts`` (the new ones added in order)."""
        texts = list(texts)
        index = self._token_index
        new = [t for t in dict.fromkeys(texts) if t not in index]
        index.update(zip(new, range(len(self._tokens), len(self._tokens) + len(new))))
        self._tokens.extend(new)
        return np.fromiter(map(index.__getitem__, texts), np.int64, len(texts))

    def node(self, parent: int, element: str, *, prop: bool = False) -> int:
        """A path: ``parent``'s child ``element`` (a prim name, ``{set=}``/``{set=name}``, or a
        property name when ``prop``). Nodes added one by one are written in the order added."""
        index = self._add_nodes(np.array([parent]), np.array([self.token(element)]), np.array([prop]))
        self._static_children.setdefault(parent, []).append(index)
        self._static_children[index] = []
        return index

    @property
    def node_count(self) -> int:
        """The number of path nodes so far (the index the next one gets)."""
        return self._node_count

    def nodes(self, parents: np.ndarray, elements: np.ndarray, props: np.ndarray) -> int:
        """A block of k paths already in depth-first order (each node's subtree follows it):
        parents (k,) node indices (earlier nodes of the block, or one node outside it, under
        which the block goes after that node's other children), elements (k,) token indices,
        props (k,) bool. Returns the first node's index; the block is that index + arange(k)."""
        first = self._add_nodes(parents, elements, props)
        outside = parents[parents < first]
        if len(outside) and not np.all(outside == outside[0]):
            raise ValueError("a block of nodes hangs under one node outside it")
        if len(parents):
            self._blocks.setdefault(int(outside[0]), []).append((first, len(parents)))
        return first

    def _add_nodes(self, parents, elements, props) -> int:
        first = self._node_count
        elements = np.asarray(elements, np.int64)
        self._parents.append(np.asarray(parents, np.int64))
        self._elements.append(np.where(np.asarray(props, bool), -elements, elements))
        self._node_count += len(elements)
        return first

    def path(self, path: str) -> int:
        """The node of an Sdf path string (prims, variant selections), its ancestors made first."""
        from pxr import Sdf

        node = 0
        for prefix in Sdf.Path(path).GetPrefixes():
            key = str(prefix)
            if key not in self._path_nodes:
                self._path_nodes[key] = self.node(node, prefix.elementString)
            node = self._path_nodes[key]
        return node

    def overs(self, leaves: dict, metadata: dict) -> dict:
        """The layer's namespace down to ``leaves`` {prim or variant path: [child prim names]}:
        ``over`` prims as ``Sdf.CreatePrimInLayer`` makes them (their children listed), variant
        sets and variants, and the pseudo-root with ``metadata`` {name: str (a token) or number
        (a double)}. Returns {leaf path: its node}."""
        from pxr import Sdf

        children: dict = {}  # path -> {child prim name: None} (ordered sets)
        variants: dict = {}  # prim path -> {variant set: {variant name: None}}

        def add(table, key, item):
            table.setdefault(key, {})[item] = None

        for leaf, names in leaves.items():
            for prefix in Sdf.Path(leaf).GetPrefixes():
                if prefix.IsPrimVariantSelectionPath():
                    set_name, variant = prefix.GetVariantSelection()
                    add(variants.setdefault(str(prefix.GetParentPath()), {}), set_name, variant)
                else:
                    add(children, str(prefix.GetParentPath()), prefix.name)
            children.setdefault(leaf, {}).update(dict.fromkeys(names))
        fields = [(key, self.token_rep(value) if isinstance(value, str) else self.double(float(value)))
                  for key, value in metadata.items()]
        self.spec(0, PSEUDO_ROOT, [*fields, ("primChildren", self.token_vector(list(children.get("/", {}))))])
        for path in dict.fromkeys([*children, *variants, *leaves]):
            if path == "/":
                continue
            node, here = self.path(path), Sdf.Path(path)
            if here.IsPrimVariantSelectionPath():
                set_name, variant = here.GetVariantSelection()
                owner = here.GetParentPath()
                set_node = self.path(str(owner.AppendVariantSelection(set_name, "")))
                names = list(variants[str(owner)][set_name])
                if variant == names[0]:  # the set's spec, once
                    self.spec(set_node, VARIANT_SET, [("variantChildren", self.token_vector(names))])
                self.spec(node, VARIANT, [("primChildren", self.token_vector(list(children.get(path, {}))))])
                continue
            fields = []
            if path in children:
                fields.append(("primChildren", self.token_vector(list(children[path]))))
            if path in variants:
                fields.append(("variantSetChildren", self.token_vector(list(variants[path]))))
            self.spec(node, PRIM, fields)
        return {leaf: self.path(leaf) for leaf in leaves}

    # values

    def _append(self, data: bytes) -> int:
        offset = self._size
        self._data.append(data)
        self._size += len(data)
        return offset

    def token_rep(self, text: str) -> int:
        return rep(TOKEN, self.token(text), inlined=True)

    def token_vector(self, texts) -> int:
        """A ``TokenVector`` value (prim children, property names), written once per distinct list."""
        key = ("tv", tuple(texts))
        if key not in self._value_cache:
            indices = np.asarray(self.tokens(texts), "<u4")
            offset = self._append(struct.pack("<Q", len(indices)) + indices.tobytes())
            self._value_cache[key] = rep(TOKEN_VECTOR, offset)
        return self._value_cache[key]

    def token_list_op(self, prepended) -> int:
        """A ``TokenListOp`` value of prepended items only (``apiSchemas``)."""
        key = ("tlo", tuple(prepended))
        if key not in self._value_cache:
            indices = np.asarray(self.tokens(prepended), "<u4")
            body = struct.pack("<BQ", 1 << 5, len(indices)) + indices.tobytes()  # HasPrependedItems
            self._value_cache[key] = rep(TOKEN_LIST_OP, self._append(body))
        return self._value_cache[key]

    def path_list_op(self, explicit_nodes) -> int:
        """An explicit ``PathListOp`` value (relationship targets) of path nodes."""
        key = ("plo", tuple(explicit_nodes))
        if key not in self._value_cache:
            indices = np.asarray(explicit_nodes, "<u4")
            body = struct.pack("<BQ", 1 | 2, len(indices)) + indices.tobytes()  # IsExplicit, HasExplicitItems
            self._value_cache[key] = rep(PATH_LIST_OP, self._append(body))
        return self._value_cache[key]

    def path_list_ops(self, nodes: np.ndarray) -> np.ndarray:
        """(k,) reps of k explicit ``PathListOp`` values of one path node each (relationship
        targets), written back to back: a header byte, a uint64 count, the uint32 node."""
        record = np.dtype([("bits", "u1"), ("count", "<u8"), ("node", "<u4")])  # packed: 13 bytes
        values = np.empty(len(nodes), record)
        values["bits"], values["count"], values["node"] = 1 | 2, 1, nodes  # IsExplicit, HasExplicitItems
        offset = self._append(values.tobytes())
        return (np.uint64(offset) + np.arange(len(nodes), dtype=np.uint64) * np.uint64(record.itemsize)) | np.uint64(
            rep(PATH_LIST_OP, 0))

    def double(self, value: float) -> int:
        """A ``double`` value: inline when a float32 holds it exactly, as OpenUSD writes it."""
        as_float = np.float32(value)
        if float(as_float) == float(value):
            return rep(DOUBLE, int(as_float.view(np.uint32)), inlined=True)
        return rep(DOUBLE, self._append(struct.pack("<d", value)))

    def scalars(self, value_type: int, values: np.ndarray) -> np.ndarray:
        """(k,) reps of k fixed-size values written back to back: values (k, w) float32 (a
        ``VEC3F`` (k, 3), a ``QUATF`` (k, 4) as (i, j, k, real), GfQuatf's memory order)."""
        values = np.ascontiguousarray(values, "<f4")
        offset = self._append(values.tobytes())
        step = values.shape[1] * 4
        return (np.uint64(offset) + np.arange(len(values), dtype=np.uint64) * np.uint64(step)) | np.uint64(
            rep(value_type, 0))

    def arrays(self, value_type: int, flat: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """(k,) array reps of ``flat[starts[i]:starts[i+1]]`` (``VEC3F`` rows of 3 float32,
        ``VEC2F`` rows of 2, ``INT`` int32): a uint64 count, then the elements (8-byte aligned;
        int arrays of ``MIN_COMPRESSED`` or more integer-coded)."""
        flat = np.ascontiguousarray(flat, _ELEMENT_TYPES[value_type]).reshape(-1)
        width = _ELEMENT_WIDTHS[value_type]
        starts = np.asarray(starts, np.int64)
        if value_type != INT:
            return self._records(value_type, flat, starts * width, width)
        # int arrays of 16 or more elements are integer-coded, as OpenUSD writes them
        lengths = np.diff(starts)
        long = lengths >= MIN_COMPRESSED
        reps = np.empty(len(lengths), np.uint64)
        for coded in (False, True):
            members = np.flatnonzero(long == coded)
            if len(members):
                rows, run = segments(starts, members)
                reps[members] = self._coded_int_records(flat[rows], run) if coded else self._records(INT, flat[rows], run)
        return reps

    def _coded_int_records(self, flat: np.ndarray, starts: np.ndarray) -> np.ndarray:
        """(k,) compressed int array reps of ``flat[starts[i]:starts[i+1]]``, each at least
        ``MIN_COMPRESSED`` long: a uint64 count, the uint64 size of the compressed bytes, then
        the array's ``coded_runs`` block."""
        blocks, block = coded_runs(flat, starts)
        size = np.diff(block)
        k = len(size)
        rel = np.zeros(k + 1, np.int64)
        np.cumsum(16 + size, out=rel[1:])
        out = np.zeros(int(rel[-1]), np.uint8)
        heads = np.stack([np.diff(starts), size], axis=1).astype("<u8").view(np.uint8)
        out[_runs(rel[:-1], np.full(k, 16))] = heads.reshape(-1)
        out[_runs(rel[:-1] + 16, size)] = blocks
        base = self._size
        self._data.append(out.tobytes())
        self._size += len(out)
        return (base + rel[:-1]).astype(np.uint64) | np.uint64(rep(INT, 0, array=True) | _COMPRESSED)

    def _records(self, value_type, flat32, starts, width=1) -> np.ndarray:
        """Write k arrays, each 8-byte aligned: a uint64 count (elements of ``width`` words), then
        its 4-byte words ``flat32[starts[i]:starts[i+1]]``; returns their reps (an empty array:
        payload 0, as OpenUSD inlines it)."""
        words = np.diff(starts)
        k = len(words)
        record_words = 2 + words
        record_words += record_words % 2
        base = self._size + (-self._size % 8)
        rel = np.zeros(k + 1, np.int64)
        np.cumsum(record_words, out=rel[1:])
        out = np.zeros(int(rel[-1]), "<u4")
        counts = (words // width).astype(np.uint64)
        out[rel[:-1]] = (counts & np.uint64(0xFFFFFFFF)).astype(np.uint32)
        out[rel[:-1] + 1] = (counts >> np.uint64(32)).astype(np.uint32)
        shift = np.repeat(rel[:-1] + 2 - starts[:-1], words)
        out[np.arange(starts[0], starts[-1]) + shift] = np.asarray(flat32[starts[0]:starts[-1]]).view("<u4")
        self._data.append(b"\0" * (base - self._size))
        self._data.append(out.tobytes())
        self._size = base + 4 * len(out)
        reps = (base + 4 * rel[:-1]).astype(np.uint64) | np.uint64(rep(value_type, 0, array=True))
        reps[words == 0] = np.uint64(rep(value_type, 0, array=True))
        return reps

    # fields, field sets and specs

    def _field(self, name: str, value_rep: int) -> int:
        key = (name, value_rep)
        index = self._field_index.get(key)
        if index is None:
            index = self._field_index[key] = self._add_fields(np.array([self.token(name)]), np.array([value_rep], np.uint64))
        return index

    def _add_fields(self, tokens: np.ndarray, reps: np.ndarray) -> int:
        first = self._field_count
        self._field_tokens.append(np.asarray(tokens, np.int64))
        self._field_reps.append(np.asarray(reps, np.uint64))
        self._field_count += len(reps)
        return first

    def spec(self, node: int, spec_type: int, fields: list) -> None:
        """One spec: ``fields`` [(name, rep)]."""
        self.specs(np.array([node]), spec_type, [(name, value) for name, value in fields])

    def specs(self, nodes: np.ndarray, spec_type: int, columns: list) -> None:
        """k specs of one type with the same field names: nodes (k,); columns [(name, rep or
        (k,) uint64 reps)] in field order (a scalar rep: the same value for all k)."""
        k = len(nodes)
        if k == 0:
            return
        table = np.empty((k, len(columns) + 1), np.int64)
        for c, (name, value) in enumerate(columns):
            if np.ndim(value) == 0:
                table[:, c] = self._field(name, int(value))
            else:
                table[:, c] = self._add_fields(np.full(k, self.token(name)), value) + np.arange(k)
        table[:, -1] = _NO_FIELD
        first = self._fieldset_size
        self._fieldsets.append(table.reshape(-1))
        self._fieldset_size += table.size
        self._specs.append((np.asarray(nodes, np.int64), first + np.arange(k, dtype=np.int64) * table.shape[1],
                            np.full(k, spec_type, np.int64)))

    # the file

    def _path_order(self) -> np.ndarray:
        """The nodes in depth-first order: each one-by-one node, its one-by-one children's
        subtrees in the order added, then the blocks under it."""
        out: list = []

        def walk(node):
            out.append(np.array([node]))
            for child in self._static_children.get(node, []):
                walk(child)
            for first, count in self._blocks.get(node, []):
                out.append(np.arange(first, first + count))

        walk(0)
        return np.concatenate(out)

    def _path_section(self) -> bytes:
        parents = np.concatenate(self._parents)
        elements = np.concatenate(self._elements)
        order = self._path_order()
        n = len(order)
        position = np.empty(n, np.int64)
        position[order] = np.arange(n)
        parent_pos = np.where(parents[order] >= 0, position[np.maximum(parents[order], 0)], -1)
        has_child = np.zeros(n, bool)
        has_child[:-1] = parent_pos[1:] == np.arange(n - 1)
        by_parent = np.argsort(parent_pos, kind="stable")
        same = parent_pos[by_parent[1:]] == parent_pos[by_parent[:-1]]
        next_sibling = np.full(n, -1, np.int64)
        next_sibling[by_parent[:-1][same]] = by_parent[1:][same]
        has_sibling = next_sibling >= 0
        jumps = np.full(n, -2, np.int64)
        jumps[has_child & ~has_sibling] = -1
        jumps[has_sibling & ~has_child] = 0
        both = has_child & has_sibling
        jumps[both] = next_sibling[both] - np.flatnonzero(both)
        return (struct.pack("<QQ", n, n) + _compressed(order) + _compressed(elements[order])
                + _compressed(jumps))

    def save(self, path: str) -> None:
        """Write the layer to ``path``."""
        sections = {}
        text = ("\0".join(self._tokens) + "\0").encode()
        packed = lz4_literals(text)
        sections["TOKENS"] = struct.pack("<QQQ", len(self._tokens), len(text), len(packed)) + packed
        sections["STRINGS"] = struct.pack("<Q", 0)
        field_reps = np.concatenate(self._field_reps).astype("<u8").tobytes()
        reps_packed = lz4_literals(field_reps)
        sections["FIELDS"] = (struct.pack("<Q", self._field_count) + _compressed(np.concatenate(self._field_tokens))
                              + struct.pack("<Q", len(reps_packed)) + reps_packed)
        fieldsets = np.concatenate(self._fieldsets)
        sections["FIELDSETS"] = struct.pack("<Q", len(fieldsets)) + _compressed(fieldsets)
        sections["PATHS"] = self._path_section()
        nodes, sets, types = (np.concatenate(column) for column in zip(*self._specs))
        sections["SPECS"] = (struct.pack("<Q", len(nodes)) + _compressed(nodes) + _compressed(sets)
                             + _compressed(types))
        with open(path, "wb") as f:
            f.write(b"\0" * _BOOTSTRAP_SIZE)
            f.writelines(self._data)
            offset = self._size
            toc = [struct.pack("<Q", len(_SECTIONS))]
            for name in _SECTIONS:
                f.write(sections[name])
                toc.append(struct.pack("<16sqq", name.encode(), offset, len(sections[name])))
                offset += len(sections[name])
            f.write(b"".join(toc))
            f.seek(0)
            f.write(b"PXR-USDC" + bytes([*VERSION, 0, 0, 0, 0, 0]) + struct.pack("<q", offset) + b"\0" * 64)
