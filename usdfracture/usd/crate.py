"""USD crate (``.usdc``) layers written from numpy arrays, for layers of very many similar specs.

OpenUSD's own route, one ``Sdf.AttributeSpec`` per property and then ``Layer.Export``, costs a
Python call per spec and as much again in the crate writer, seconds for the ~200 000 specs of
10 000 shards (docs/benchmarks.md). Here a whole column of specs (one property of every shard)
is one set of array operations, and the file is laid out as OpenUSD's reader expects
(``docs/crate.md`` gives every section's bytes):

- an 88-byte bootstrap (``PXR-USDC``, the version, the offset of the table of contents);
- the values, each found by a 64-bit ``ValueRep`` (type, flags, payload): small values inline
  in the payload, the rest at the file offset the payload holds (arrays: a uint64 count, then
  the elements: 8-byte aligned as they are, or int arrays of ``MIN_COMPRESSED`` or more
  integer-coded and compressed, as OpenUSD writes them); a relationship target list is written
  once per distinct list;
- the structural sections: tokens, strings, fields (token, value rep), field sets (runs of
  field indices ended by ~0), the path tree (depth first: path index, element token, jump)
  and the specs (path index, field set, spec type); each distinct field and field set is
  written once, integer lists use OpenUSD's integer coding (deltas, 2-bit size codes), and
  every compressed buffer is one LZ4 block (``compress``), as TfFastCompression writes it.

The layout follows ``pxr/usd/sdf/crateFile.cpp`` (crate version 0.8.0, the version OpenUSD's own
writer produces). ``tests/test_crate*.py`` hold every layer this module writes to the one
OpenUSD writes from the same specs, and read them with a reader of their own, with tinyusdz and
with the oldest usd-core the project declares.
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


def compress(data: bytes) -> bytes:
    """``data`` as TfFastCompression writes it: a zero byte (one chunk), then one LZ4 block
    (``LZ4_compress_default``, as OpenUSD's writer calls it)."""
    import lz4.block

    return b"\0" + lz4.block.compress(data, mode="default", store_size=False)


def encode_ints(values: np.ndarray) -> bytes:
    """One list of 32-bit integers integer-coded (``Usd_IntegerCompression``) and compressed."""
    if len(values) == 0:
        return compress(b"")
    data, at = int_coding(values, np.array([0, len(values)]))
    return compress(data.tobytes())


def int_coding(values: np.ndarray, starts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """OpenUSD's integer coding (``Usd_IntegerCompression``, before its LZ4 step) of each non-empty
    run ``values[starts[i]:starts[i+1]]`` of 32-bit integers (the low 32 bits of each value), all
    k at once: (the codings back to back, uint8; where each starts in them (k + 1,)). A coding:
    a common delta (int32: the most frequent int8 delta, ties to the largest; OpenUSD takes the
    most frequent of all, but any value decodes), a 2-bit code per delta from the previous value
    (the first from 0: code 0 the common delta, 1/2/3 an int8/int16/int32 delta follows; four to
    a byte, the first in the low bits), then the other deltas at those sizes, little-endian."""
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
    at = np.zeros(k + 1, np.int64)
    np.cumsum(4 + code_bytes + vint_bytes, out=at[1:])
    out = np.zeros(int(at[-1]), np.uint8)
    out[(at[:-1, None] + np.arange(4)).reshape(-1)] = common.astype("<i4").view(np.uint8)
    out[_runs(at[:-1] + 4, code_bytes)] = packed
    out[_runs(at[:-1] + 4 + code_bytes, vint_bytes)] = vints
    return out, at


def _runs(firsts: np.ndarray, lengths: np.ndarray) -> np.ndarray:
    """The positions ``firsts[i] + arange(lengths[i])`` for every i, concatenated."""
    lengths = np.asarray(lengths, np.int64)
    offsets = np.cumsum(lengths) - lengths
    return np.repeat(np.asarray(firsts, np.int64) - offsets, lengths) + np.arange(int(lengths.sum()))


def _first_seen(columns: list) -> tuple[np.ndarray, np.ndarray]:
    """Distinct rows of the n-row table ``columns`` [(n,) non-negative int arrays, values below
    2**32], in the order they first appear: (where each first appears (u,), the index of each
    row's distinct value among them (n,)). Columns are packed into as few 64-bit keys as their
    values' bits allow; each key is one integer sort."""
    key = bits = None
    for column in columns:
        column = np.asarray(column).astype(np.uint64)
        width = max(int(column.max()).bit_length(), 1) if len(column) else 1
        if key is not None and bits + width > 64:  # a new key: the distinct rows so far, then this column
            _, first, key = np.unique(key, return_index=True, return_inverse=True)
            key, bits = key.reshape(-1).astype(np.uint64), max(len(first) - 1, 1).bit_length()
        key, bits = (column, width) if key is None else ((key << np.uint64(width)) | column, bits + width)
    _, first, key = np.unique(key, return_index=True, return_inverse=True)
    order = np.argsort(first, kind="stable")
    rank = np.empty(len(first), np.int64)
    rank[order] = np.arange(len(first))
    return first[order], rank[key.reshape(-1)]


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
        self._specs: list[tuple] = []  # (path nodes (k,), field indices (k, c), spec types (k,))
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
        """An explicit ``PathListOp`` value (relationship targets) of path nodes, written once per
        distinct list."""
        key = ("plo", tuple(explicit_nodes))
        if key not in self._value_cache:
            indices = np.asarray(explicit_nodes, "<u4")
            body = struct.pack("<BQ", 1 | 2, len(indices)) + indices.tobytes()  # IsExplicit, HasExplicitItems
            self._value_cache[key] = rep(PATH_LIST_OP, self._append(body))
        return self._value_cache[key]

    def path_list_ops(self, nodes: np.ndarray) -> np.ndarray:
        """(k,) reps of k explicit ``PathListOp`` values of one path node each (relationship
        targets), each distinct one written once (as ``path_list_op`` writes it), the new ones
        back to back: a header byte, a uint64 count, the uint32 node."""
        distinct, inverse = np.unique(np.asarray(nodes, np.int64), return_inverse=True)
        keys = [("plo", (node,)) for node in distinct.tolist()]
        reps = np.fromiter((self._value_cache.get(key, 0) for key in keys), np.uint64, len(keys))  # 0: not yet
        new = np.flatnonzero(reps == 0)
        if len(new):
            record = np.dtype([("bits", "u1"), ("count", "<u8"), ("node", "<u4")])  # packed: 13 bytes
            values = np.empty(len(new), record)
            values["bits"], values["count"], values["node"] = 1 | 2, 1, distinct[new]  # IsExplicit, HasExplicitItems
            offset = self._append(values.tobytes())
            reps[new] = (np.uint64(offset) + np.arange(len(new), dtype=np.uint64) * np.uint64(record.itemsize)
                         ) | np.uint64(rep(PATH_LIST_OP, 0))
            self._value_cache.update(zip((keys[i] for i in new.tolist()), reps[new].tolist()))
        return reps[inverse.reshape(-1)]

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
        the array's ``int_coding`` compressed (``compress``)."""
        import lz4.block

        codings, at = int_coding(flat, starts)
        raw, bounds, pack = codings.tobytes(), at.tolist(), lz4.block.compress
        blocks = [pack(raw[a:b], store_size=False) for a, b in zip(bounds[:-1], bounds[1:])]
        size = np.fromiter(map(len, blocks), np.int64, len(blocks)) + 1  # the chunk count byte too
        heads = np.stack([np.diff(starts), size], axis=1).astype("<u8").tobytes()
        # each array: its count, the compressed size, a zero byte (one chunk), the LZ4 block
        self._data.extend(heads[16 * i:16 * i + 16] + b"\0" + block for i, block in enumerate(blocks))
        offsets = self._size + np.cumsum(16 + size) - (16 + size)
        self._size += int(np.sum(16 + size))
        return offsets.astype(np.uint64) | np.uint64(rep(INT, 0, array=True) | _COMPRESSED)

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
        table = np.empty((k, len(columns)), np.int64)
        for c, (name, value) in enumerate(columns):
            if np.ndim(value) == 0:
                table[:, c] = self._field(name, int(value))
            else:
                table[:, c] = self._add_fields(np.full(k, self.token(name)), value) + np.arange(k)
        self._specs.append((np.asarray(nodes, np.int64), table, np.full(k, spec_type, np.int64)))

    def _field_and_set_sections(self, tables: list) -> tuple[bytes, bytes, np.ndarray]:
        """The FIELDS and FIELDSETS sections, each distinct field (token, rep) and each distinct
        field set written once, as OpenUSD writes them, in the order the specs first use them;
        tables: each ``specs`` call's (k, c) field indices. Returns (fields, field sets, each
        spec's field set index (s,))."""
        tokens, reps = np.concatenate(self._field_tokens), np.concatenate(self._field_reps)
        _, rep_id = np.unique(reps, return_inverse=True)
        kept, field_of = _first_seen([tokens, rep_id.reshape(-1)])
        field_reps = reps[kept].astype("<u8").tobytes()
        reps_packed = compress(field_reps)
        fields = (struct.pack("<Q", len(kept)) + _compressed(tokens[kept])
                  + struct.pack("<Q", len(reps_packed)) + reps_packed)
        # every spec's field set as a row padded to the widest: its fields, ~0, then -1; told apart
        # by the fields alone, numbered from 1 (the padding 0)
        width = np.concatenate([np.full(len(t), t.shape[1]) for t in tables])
        rows = np.full((len(width), max(int(width.max()), 1) + 1), -1, np.int64)
        at = 0
        for t in tables:
            rows[at:at + len(t), :t.shape[1]] = field_of[t]
            rows[at:at + len(t), t.shape[1]] = _NO_FIELD
            at += len(t)
        fields_only = np.where((rows >= 0) & (rows != _NO_FIELD), rows + 1, 0)[:, :-1]
        kept, set_of = _first_seen(list(fields_only.T))
        sets = rows[kept]
        starts = np.zeros(len(kept), np.int64)
        np.cumsum(width[kept][:-1] + 1, out=starts[1:])
        flat = sets[sets >= 0]
        return fields, struct.pack("<Q", len(flat)) + _compressed(flat), starts[set_of]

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
        packed = compress(text)
        sections["TOKENS"] = struct.pack("<QQQ", len(self._tokens), len(text), len(packed)) + packed
        sections["STRINGS"] = struct.pack("<Q", 0)
        nodes, tables, types = zip(*self._specs)
        sections["FIELDS"], sections["FIELDSETS"], sets = self._field_and_set_sections(tables)
        sections["PATHS"] = self._path_section()
        nodes, types = np.concatenate(nodes), np.concatenate(types)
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
