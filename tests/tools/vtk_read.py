#!/usr/bin/python3
"""Independent reader for the VTK XML files magsep writes (.vtp, .vti, .vtu, .pvd).

Standard library only, so that it checks the C writer against the file format rather than
against shared code: the XML header (everything before <AppendedData) is parsed with
xml.etree, the raw appended blocks with struct (zlib-compressed blocks, compressor=
"vtkZLibDataCompressor", with zlib). Field data: String arrays. It validates the structure (block byte counts,
blocks tiling the appended section exactly, tuple counts, cell offsets/connectivity) and prints
a JSON summary: number of points/cells, and for each array its name, type, number of
components, number of tuples, first/last tuple, min/max and the CRC-32 of its raw bytes.

usage: vtk_read.py [--flat] FILE
  --flat   print one "key<TAB>json-value" line per scalar (keys like point_data.0.name),
           easy to read from C without a JSON parser.
Exit status: 0 ok, 1 usage, 2 invalid or unreadable file (message on stderr).
"""
import json
import os
import re
import struct
import sys
import xml.etree.ElementTree as ET
import zlib

TYPES = {
    "Int8": ("b", 1), "UInt8": ("B", 1), "Int16": ("h", 2), "UInt16": ("H", 2),
    "Int32": ("i", 4), "UInt32": ("I", 4), "Int64": ("q", 8), "UInt64": ("Q", 8),
    "Float32": ("f", 4), "Float64": ("d", 8),
}


class ReadError(Exception):
    pass


def need(cond, msg):
    if not cond:
        raise ReadError(msg)


def int_attr(elem, name, default=None):
    v = elem.get(name)
    if v is None:
        need(default is not None, "<%s> lacks attribute %s" % (elem.tag, name))
        return default
    try:
        return int(v)
    except ValueError:
        raise ReadError("<%s %s=%r> is not an integer" % (elem.tag, name, v))


def float_list(elem, name, n):
    v = elem.get(name)
    need(v is not None, "<%s> lacks attribute %s" % (elem.tag, name))
    try:
        vals = [float(x) for x in v.split()]
    except ValueError:
        raise ReadError("<%s %s=%r> is not a list of numbers" % (elem.tag, name, v))
    need(len(vals) == n, "<%s %s=%r> needs %d values" % (elem.tag, name, v, n))
    return vals


class Appended:
    """The raw appended section: blocks addressed by offset from just after the '_'."""

    def __init__(self, raw, start, endian, header_type, compressed=False):
        self.raw = raw
        self.start = start
        self.endian = endian
        self.hcode, self.hsize = {"UInt64": ("Q", 8), "UInt32": ("I", 4)}[header_type]
        self.compressed = compressed
        self.spans = []

    def header_words(self, pos, n, offset):
        end = pos + n * self.hsize
        need(pos >= 0 and end <= len(self.raw), "compressed header at offset %d runs past the end" % offset)
        return struct.unpack("%s%d%s" % (self.endian, n, self.hcode), self.raw[pos:end])

    def zblock(self, offset):
        """vtkZLibDataCompressor layout: [npieces, blocksize, lastsize, csize_1..n], pieces."""
        pos = self.start + offset
        nb, bs, last = self.header_words(pos, 3, offset)
        need(nb < 1 << 32 and (nb == 0 or bs > 0), "bad compressed header at offset %d" % offset)
        sizes = self.header_words(pos + 3 * self.hsize, nb, offset) if nb else ()
        at = pos + (3 + nb) * self.hsize
        out = []
        for k, cs in enumerate(sizes):
            need(at + cs <= len(self.raw), "compressed piece %d at offset %d runs past the end" % (k, offset))
            try:
                piece = zlib.decompress(self.raw[at:at + cs])
            except zlib.error as e:
                raise ReadError("compressed piece %d of the block at offset %d: %s" % (k, offset, e))
            want = last if (k == nb - 1 and last) else bs
            need(len(piece) == want, "compressed piece %d at offset %d: %d bytes, expected %d"
                 % (k, offset, len(piece), want))
            out.append(piece)
            at += cs
        self.spans.append((offset, at - self.start))
        return b"".join(out)

    def block(self, offset):
        if self.compressed:
            return self.zblock(offset)
        pos = self.start + offset
        need(offset >= 0 and pos + self.hsize <= len(self.raw),
             "appended offset %d is outside the file" % offset)
        (nbytes,) = struct.unpack(self.endian + self.hcode, self.raw[pos:pos + self.hsize])
        end = pos + self.hsize + nbytes
        need(end <= len(self.raw), "block at offset %d (%d bytes) runs past the end of the file"
             % (offset, nbytes))
        self.spans.append((offset, end - self.start))
        return self.raw[pos + self.hsize:end]

    def check_tiling(self):
        """Blocks must follow one another without gaps or overlaps, then the closing tags."""
        spans = sorted(self.spans)
        at = 0
        for s, e in spans:
            need(s == at, "appended blocks do not tile the section: block at %d, expected %d"
                 % (s, at))
            at = e
        tail = self.raw[self.start + at:]
        need(re.fullmatch(rb"\s*</AppendedData>\s*</VTKFile>\s*", tail) is not None,
             "unexpected bytes after the last appended block: %r" % tail[:60])


def summarize(elem, app, endian, ntuples_expected, where):
    """Decode one <DataArray> and return its summary (and the decoded values)."""
    need(elem.tag == "DataArray", "expected <DataArray> in %s, got <%s>" % (where, elem.tag))
    tname = elem.get("type")
    need(tname in TYPES, "%s: unknown DataArray type %r" % (where, tname))
    code, size = TYPES[tname]
    ncomp = int_attr(elem, "NumberOfComponents", 1)
    need(ncomp >= 1, "%s: NumberOfComponents = %d" % (where, ncomp))
    fmt = elem.get("format")
    need(fmt == "appended", "%s: only format=\"appended\" is supported, got %r" % (where, fmt))
    need(app is not None, "%s: appended DataArray but no <AppendedData>" % where)
    data = app.block(int_attr(elem, "offset"))
    need(len(data) % (size * ncomp) == 0,
         "%s: %d bytes is not a whole number of %d-component %s tuples"
         % (where, len(data), ncomp, tname))
    nvalues = len(data) // size
    ntuples = nvalues // ncomp
    name = elem.get("Name")
    if ntuples_expected is not None:
        need(ntuples == ntuples_expected, "%s array %r: %d tuples, expected %d"
             % (where, name, ntuples, ntuples_expected))
    values = struct.unpack("%s%d%s" % (endian, nvalues, code), data)
    s = {
        "name": name,
        "type": tname,
        "ncomp": ncomp,
        "ntuples": ntuples,
        "nbytes": len(data),
        "crc32": zlib.crc32(data) & 0xFFFFFFFF,
        "first": list(values[:ncomp]) if ntuples else None,
        "last": list(values[-ncomp:]) if ntuples else None,
        "min": min(values) if values else None,
        "max": max(values) if values else None,
    }
    return s, values


def attribute_arrays(piece, tag, app, endian, ntuples, where, keep=False):
    out = []
    elem = piece.find(tag)
    if elem is None:
        return out
    for i, da in enumerate(elem):
        s, v = summarize(da, app, endian, ntuples, "%s %s[%d]" % (where, tag, i))
        if keep:
            s["values"] = v
        out.append(s)
    return out


def field_arrays(dset, app, where):
    """<FieldData> of the dataset: String arrays (NUL-terminated strings, one after the other)."""
    out = []
    fd = dset.find("FieldData")
    if fd is None:
        return out
    for i, a in enumerate(fd):
        w = "%s FieldData[%d]" % (where, i)
        need(a.tag in ("Array", "DataArray"), "%s: unexpected <%s>" % (w, a.tag))
        need(a.get("type") == "String", "%s: only String field data is written, got %r" % (w, a.get("type")))
        need(a.get("format") == "appended" and app is not None, "%s: must be appended" % w)
        n = int_attr(a, "NumberOfTuples")
        data = app.block(int_attr(a, "offset"))
        need(n == 0 and data == b"" or data.endswith(b"\0"), "%s: strings must end with NUL" % w)
        vals = [v.decode("utf-8") for v in data.split(b"\0")[:-1]] if data else []
        need(len(vals) == n, "%s %r: %d strings, NumberOfTuples=%d" % (w, a.get("Name"), len(vals), n))
        out.append({"name": a.get("Name"), "type": "String", "ntuples": n, "values": vals})
    return out


def by_name(elem, name, where):
    for da in elem:
        if da.get("Name") == name:
            return da
    raise ReadError("%s lacks the %r DataArray" % (where, name))


def read_topology(elem, app, endian, ncells, npoints, where, with_types):
    """connectivity/offsets(/types) of Verts, Lines, Strips, Polys or Cells."""
    out = {}
    conn_s, conn = summarize(by_name(elem, "connectivity", where), app, endian, None,
                             where + " connectivity")
    off_s, off = summarize(by_name(elem, "offsets", where), app, endian, ncells,
                           where + " offsets")
    need(conn_s["ncomp"] == 1 and off_s["ncomp"] == 1, where + ": connectivity/offsets ncomp != 1")
    prev = 0
    for i, o in enumerate(off):
        need(o >= prev, "%s: offsets[%d] = %d < %d" % (where, i, o, prev))
        prev = o
    need(prev == len(conn), "%s: last offset %d != connectivity length %d"
         % (where, prev, len(conn)))
    for j, c in enumerate(conn):
        need(0 <= c < npoints, "%s: connectivity[%d] = %d not in [0, %d)" % (where, j, c, npoints))
    out["connectivity"] = conn_s
    out["offsets"] = off_s
    if with_types:
        types_s, _ = summarize(by_name(elem, "types", where), app, endian, ncells,
                               where + " types")
        need(types_s["type"] == "UInt8", where + ": types must be UInt8")
        out["types"] = types_s
    return out


def read_points(piece, app, endian, npoints, where, keep=False):
    pts = piece.find("Points")
    need(pts is not None, where + " lacks <Points>")
    need(len(pts) == 1, where + " <Points> must hold one DataArray")
    s, v = summarize(pts[0], app, endian, npoints, where + " Points")
    need(s["ncomp"] == 3, where + " Points must have 3 components")
    if keep:
        s["values"] = v
    return s


def read_dataset(path, keep=False):
    """The summary of one file; keep=True also gives each array's decoded values (a flat
    tuple, components interleaved) under "values" (for comparisons at full precision)."""
    with open(path, "rb") as f:
        raw = f.read()
    cut = raw.find(b"<AppendedData")
    app_start = None
    if cut >= 0:
        # Names in the header are escaped, so the first "<AppendedData" is the real one; the
        # dataset element is closed before it, leaving only <VTKFile> to close.
        close = raw.find(b">", cut)
        need(close > 0, "unterminated <AppendedData> tag")
        tag = raw[cut:close + 1].decode("utf-8")
        m = re.search(r'\bencoding\s*=\s*"([^"]*)"', tag)
        need(m is not None and m.group(1) == "raw", "AppendedData encoding must be raw: " + tag)
        u = raw.find(b"_", close + 1)
        need(u > 0 and raw[close + 1:u].strip() == b"", "AppendedData does not start with '_'")
        app_start = u + 1
        header = raw[:cut] + b"</VTKFile>"
    else:
        header = raw
    try:
        root = ET.fromstring(header)
    except ET.ParseError as e:
        raise ReadError("XML header does not parse: %s" % e)
    need(root.tag == "VTKFile", "root element is <%s>, not <VTKFile>" % root.tag)
    ftype = root.get("type")
    order = root.get("byte_order", "LittleEndian")
    need(order in ("LittleEndian", "BigEndian"), "bad byte_order %r" % order)
    endian = "<" if order == "LittleEndian" else ">"
    htype = root.get("header_type", "UInt32")
    need(htype in ("UInt32", "UInt64"), "bad header_type %r" % htype)
    comp = root.get("compressor")
    need(comp in (None, "vtkZLibDataCompressor"), "unsupported compressor %r" % comp)
    out = {
        "file": os.path.basename(path),
        "type": ftype,
        "version": root.get("version"),
        "byte_order": order,
        "header_type": htype,
        "compressed": comp is not None,
    }

    if ftype == "Collection":
        need(app_start is None, "a Collection has no appended data")
        coll = root.find("Collection")
        need(coll is not None and len(root) == 1, "Collection file lacks <Collection>")
        base = os.path.dirname(path)
        ds = []
        for d in coll:
            need(d.tag == "DataSet", "unexpected <%s> in <Collection>" % d.tag)
            need(d.get("file") is not None and d.get("timestep") is not None,
                 "<DataSet> needs file and timestep")
            ds.append({
                "timestep": float(d.get("timestep")),
                "part": int_attr(d, "part", 0),
                "group": d.get("group", ""),
                "file": d.get("file"),
                "exists": os.path.isfile(os.path.join(base, d.get("file"))),
            })
        out["ndatasets"] = len(ds)
        out["datasets"] = ds
        return out

    app = Appended(raw, app_start, endian, htype, comp is not None) if app_start is not None else None
    need(len(root) == 1, "<VTKFile> must hold exactly one dataset element")
    dset = root[0]
    need(dset.tag == ftype, "VTKFile type=%r but dataset element is <%s>" % (ftype, dset.tag))
    pieces = dset.findall("Piece")
    need(len(pieces) == 1, "exactly one <Piece> supported, found %d" % len(pieces))
    piece = pieces[0]

    if ftype == "PolyData":
        npoints = int_attr(piece, "NumberOfPoints")
        counts = {k: int_attr(piece, "NumberOf" + k, 0) for k in ("Verts", "Lines", "Strips", "Polys")}
        ncells = sum(counts.values())
        out["npoints"] = npoints
        out["ncells"] = ncells
        out["nverts"] = counts["Verts"]
        out["points"] = read_points(piece, app, endian, npoints, "PolyData", keep)
        for k, n in counts.items():
            elem = piece.find(k)
            if n > 0 or elem is not None:
                need(elem is not None, "PolyData has NumberOf%s=%d but no <%s>" % (k, n, k))
                out[k.lower()] = read_topology(elem, app, endian, n, npoints, k, False)
    elif ftype == "ImageData":
        ext = [int(x) for x in dset.get("WholeExtent", "").split()]
        need(len(ext) == 6, "ImageData WholeExtent needs 6 integers")
        pext = [int(x) for x in piece.get("Extent", "").split()]
        need(pext == ext, "Piece Extent %r differs from WholeExtent %r" % (pext, ext))
        dims = [ext[2 * d + 1] - ext[2 * d] + 1 for d in range(3)]
        need(min(dims) >= 1, "empty extent %r" % ext)
        npoints = dims[0] * dims[1] * dims[2]
        ncells = 1
        for n in dims:
            ncells *= (n - 1) if n > 1 else 1
        out["whole_extent"] = ext
        out["origin"] = float_list(dset, "Origin", 3)
        out["spacing"] = float_list(dset, "Spacing", 3)
        out["npoints"] = npoints
        out["ncells"] = ncells
    elif ftype == "UnstructuredGrid":
        npoints = int_attr(piece, "NumberOfPoints")
        ncells = int_attr(piece, "NumberOfCells")
        out["npoints"] = npoints
        out["ncells"] = ncells
        out["points"] = read_points(piece, app, endian, npoints, "UnstructuredGrid")
        cells = piece.find("Cells")
        need(cells is not None, "UnstructuredGrid lacks <Cells>")
        out["cells"] = read_topology(cells, app, endian, ncells, npoints, "Cells", True)
    else:
        raise ReadError("unsupported VTKFile type %r" % ftype)

    out["field_data"] = field_arrays(dset, app, ftype)
    out["point_data"] = attribute_arrays(piece, "PointData", app, endian, npoints, ftype, keep)
    out["cell_data"] = attribute_arrays(piece, "CellData", app, endian, ncells, ftype)
    if app is not None:
        app.check_tiling()
    else:
        need(not re.search(rb'format\s*=\s*"appended"', raw), "appended arrays but no AppendedData")
    return out


def flatten(prefix, v, out):
    if isinstance(v, dict):
        for k, x in v.items():
            flatten(prefix + "." + k if prefix else k, x, out)
    elif isinstance(v, list):
        out.append((prefix + ".n", json.dumps(len(v))))
        for i, x in enumerate(v):
            flatten("%s.%d" % (prefix, i), x, out)
    else:
        out.append((prefix, json.dumps(v)))


def main(argv):
    flat = "--flat" in argv[1:]
    args = [a for a in argv[1:] if a != "--flat"]
    if len(args) != 1:
        sys.stderr.write(__doc__)
        return 1
    try:
        summary = read_dataset(args[0])
    except (OSError, ReadError, UnicodeDecodeError, struct.error) as e:
        sys.stderr.write("vtk_read: %s: %s\n" % (args[0], e))
        return 2
    if flat:
        lines = []
        flatten("", summary, lines)
        sys.stdout.write("".join("%s\t%s\n" % kv for kv in lines))
    else:
        json.dump(summary, sys.stdout, indent=1)
        sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
