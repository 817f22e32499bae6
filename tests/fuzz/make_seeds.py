#!/usr/bin/env python3
"""Writes the seed inputs of the fuzz targets: OUT/<target>/<name> (default OUT: ./seeds).

The seeds are small valid and invalid inputs, written here by hand, plus the I/O test corpus
(tests/data/io) for the mesh readers and a snippet of the bundled head. libFuzzer starts from
them; the corpus kept in tests/fuzz/corpus is what `-merge=1` keeps of seeds and findings.
"""
import math
import os
import shutil
import struct
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))
OUT = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.getcwd(), "seeds")


def put(target, name, data):
    d = os.path.join(OUT, target)
    os.makedirs(d, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(d, name), "wb") as f:
        f.write(data)


def copy_io(target, prefix_or_ext):
    for sub in ("good", "bad"):
        d = os.path.join(ROOT, "tests", "data", "io", sub)
        for fn in sorted(os.listdir(d)):
            if fn.startswith(prefix_or_ext) or fn.endswith("." + prefix_or_ext):
                with open(os.path.join(d, fn), "rb") as f:
                    put(target, sub + "_" + fn, f.read())


def head_snippet(nv):
    """The first nv vertices of the bundled head and its faces among them (1-based)."""
    v, f = [], []
    with open(os.path.join(ROOT, "data", "head_cgal.obj")) as fh:
        for line in fh:
            t = line.split()
            if t and t[0] == "v" and len(v) < nv:
                v.append(t[1:4])
            elif t and t[0] == "f":
                idx = [int(x.split("/")[0]) for x in t[1:]]
                if max(idx) <= nv:
                    f.append(idx)
    return v, f


# --- xyz
copy_io("xyz", "xyz")
put("xyz", "one", "1 2 3\n")
put("xyz", "columns", "# x y z nx ny nz\n0 0 0 0 0 1\n1.5 -2e3 +4 1 0 0\n\n-0 1e-400 7\n")
put("xyz", "crlf_bom", b"\xef\xbb\xbf1 2 3\r\n4 5 6\r\n")
put("xyz", "no_newline", "1 2 3\n4 5 6")
put("xyz", "bad_overflow", "1 2 1e999\n")
put("xyz", "bad_hex", "0x1p3 2 3\n")
put("xyz", "utf8_comment", "# caf\xc3\xa9\n1 2 3\n".encode("latin-1"))
v, f = head_snippet(40)
put("xyz", "head40", "".join(" ".join(p) + "\n" for p in v))

# --- obj
copy_io("obj", "obj")
v, f = head_snippet(60)
put("obj", "head60", "".join("v " + " ".join(p) + "\n" for p in v) +
    "".join("f " + " ".join(map(str, t)) + "\n" for t in f))
put("obj", "slashes", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt 0 0\nvn 0 0 1\n"
    "f 1/1 2/1 3/1\nf 1//1 2//1 4//1\nf 1/1/1 3/1/1 4/1/1\nf -1 -2 -3 -4\n")
put("obj", "keywords", "mtllib a.mtl\no thing\ng group\ns off\nusemtl m\nv 0 0 0 1\n"
    "v 1 0 0 0.5 0.5 0.5\nv 0 1 0\nl 1 2\np 1\nf 1 2 3 # tri\n")
put("obj", "bad_face_float", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3.0\n")
put("obj", "bad_index_huge", "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99999999999999999999\n")

# --- off
copy_io("off", "off")
put("off", "tetra", "OFF\n4 4 6\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n3 0 2 1\n3 0 1 3\n3 0 3 2\n3 1 2 3\n")
put("off", "counts_inline", "OFF 3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n")
put("off", "coff", "COFF\n3 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n3 0 1 2 1 1 1\n")
put("off", "stcnoff_comments", "# header next\nSTCNOFF\n# counts\n3 1\n0 0 0 0 0 1 1 1 1 1 0 0\n"
    "1 0 0 0 0 1 1 1 1 1 1 0\n0 1 0 0 0 1 1 1 1 1 0 1\n3 0 1 2\n")
put("off", "binary", b"OFF BINARY\n" + struct.pack(">iii", 3, 1, 0) + b"\0" * 36)

# --- ply
copy_io("ply", "ply")


def ply_binary(endian, vtype="f", itype="i", ctype="B", extra=True):
    fmt = "binary_little_endian" if endian == "<" else "binary_big_endian"
    names = {"f": "float", "d": "double", "h": "short", "i": "int", "B": "uchar", "H": "ushort", "I": "uint"}
    h = "ply\nformat %s 1.0\ncomment fuzz seed\nelement vertex 4\n" % fmt
    h += "".join("property %s %s\n" % (names[vtype], a) for a in "xyz")
    if extra:
        h += "property uchar red\n"
    h += "element face 2\nproperty list %s %s vertex_indices\n" % (names[ctype], names[itype])
    if extra:
        h += "property float quality\n"
    h += "element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n"
    body = b""
    for p in [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]:
        body += struct.pack(endian + vtype * 3, *p) + (b"\x07" if extra else b"")
    for t in [(0, 1, 2), (0, 2, 3, 1)]:
        body += struct.pack(endian + ctype + itype * len(t), len(t), *t)
        if extra:
            body += struct.pack(endian + "f", 0.5)
    body += struct.pack(endian + "ii", 0, 1)
    return h.encode() + body


put("ply", "bin_le_extra", ply_binary("<"))
put("ply", "bin_be_double", ply_binary(">", "d", "I", "H", False))
put("ply", "bin_le_short", ply_binary("<", "h", "i", "B", False))
put("ply", "ascii_order", "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar uint vertex_index\n"
    "element vertex 3\nproperty double z\nproperty double y\nproperty double x\nproperty int flags\n"
    "end_header\n3 2 1 0\n0 0 0 1\n0 0 1 2\n0 1 0 3\n")

# vertex colours (fuzz_ply asks for them too): the types and their scaling, and refusals
put("ply", "colours_ascii", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
    "property float z\nproperty uchar red\nproperty uchar green\nproperty uchar blue\nelement face 1\n"
    "property list uchar int vertex_indices\nend_header\n0 0 0 255 0 0\n1 0 0 0 255 0\n0 1 0 0 0 255\n3 0 1 2\n")
put("ply", "colours_types", "ply\nformat ascii 1.0\nelement vertex 2\nproperty double x\nproperty double y\n"
    "property double z\nproperty ushort red\nproperty float green\nproperty int blue\nend_header\n"
    "0 0 0 65535 0.5 7\n1 2 3 257 1e9 0\n")
put("ply", "colours_out_of_range", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
    "property float z\nproperty short red\nproperty short green\nproperty short blue\nend_header\n0 0 0 300 -1 5\n")
put("ply", "colours_nan", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
    "property float z\nproperty float red\nproperty float green\nproperty float blue\nend_header\n0 0 0 nan 0 1\n")
put("ply", "colours_list", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\n"
    "property float z\nproperty list uchar uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n"
    "0 0 0 1 9 0 1\n")
put("ply", "colours_bin_be", b"ply\nformat binary_big_endian 1.0\nelement vertex 2\nproperty double x\n"
    b"property double y\nproperty double z\nproperty float red\nproperty double green\nproperty uint8 blue\n"
    b"end_header\n" + struct.pack(">dddfdB", 0, 0, 0, 0.25, -3.0, 9) + struct.pack(">dddfdB", 1, 1, 1, 2.0, 0.5, 200))

# --- landmarks (all four text formats go to the same target)
put("landmarks", "landmarks3d", "# k x y z\n0 0.5 8 0\n12 -1e-3 2.5e2 +3\n1486 1 2 3\n")
put("landmarks", "landmarks3d_dup", "3 0 0 0\n3 1 1 1\n")
put("landmarks", "observations2d", "# k c u v\n0 0 320.5 240\n7 1 -12 1e3\n7 0 1 2\n")
put("landmarks", "observations2d_range", "5000 9 1 2\n")
put("landmarks", "cameras", "800 0 320 0 0 800 240 0 0 0 1 0\n"
    "1 2 3 4 0 1 4 5 5 6 0 7 # second\n")
put("landmarks", "camera_singular", "1 0 0 0 0 1 0 0 0 0 0 1\n")
put("landmarks", "bad_number", "0 1 2 nan\n")
put("landmarks", "underflow", "0 1e-999 -1e-999 0\n")
put("landmarks", "crlf_bom", b"\xef\xbb\xbf0 1 2 3\r\n1 4 5 6\r\n")
put("landmarks", "pp_meshlab",
    '<!DOCTYPE PickedPoints>\n<PickedPoints>\n <DocumentData>\n  <DataFileName name="head.obj"/>\n'
    '  <templateName name=""/>\n </DocumentData>\n'
    ' <point x="-6.5" y="12.25" z="1" active="1" name="left eye"/>\n'
    " <!-- a comment <point x='0'/> -->\n"
    " <point name='nose &amp; tip' z=\"0\" y=\"10\" x=\"-7\"/>\n"
    ' <point x="1" y="2" z="3" active="0" name="off"></point>\n</PickedPoints>\n')
put("landmarks", "pp_decl", '<?xml version="1.0"?>\n<PickedPoints><point x="1" y="2" z="3" '
    'name="&#65;&#x42;&lt;"/><![CDATA[ x ]]></PickedPoints>')
put("landmarks", "pp_bad_end", "<PickedPoints>\n<point x=\"1\" y=\"2\" z=\"3\" name=\"a\"/>\n</Picked>\n")
put("landmarks", "pp_bad_entity", "<PickedPoints><point x=\"1\" y=\"2\" z=\"3\" name=\"&bogus;\"/></PickedPoints>")

# --- binding (format in src/binding.cpp)


def fnv1a(b):
    h = 1469598103934665603
    for c in b:
        h ^= c
        h = (h * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def pad8(b):
    return b + b"\0" * ((-len(b)) % 8)


def binding(rows, rest, controls, corners, tris=(), box_scale=1.1, short=True):
    n, m = len(rows), len(controls)
    e = sum(len(r) for r in rows)
    flags = (1 if corners else 0) | (2 if tris else 0) | (4 if short else 0)
    mesh_m = m - 8 if corners else m
    ix = "H" if short else "I"
    b = b"DFFDBIND" + struct.pack("<IIIIIIII", 1, flags, n, m, mesh_m, e, len(tris), 0)
    b += struct.pack("<d", box_scale if corners else 0.0)
    starts, acc = [0], 0
    for r in rows:
        acc += len(r)
        starts.append(acc)
    b += struct.pack("<%dI" % (n + 1), *starts)
    b += b"".join(struct.pack("<" + ix, c) for r in rows for c, _ in r)
    b = pad8(b)
    b += b"".join(struct.pack("<d", w) for r in rows for _, w in r)
    b += b"".join(struct.pack("<3d", *p) for p in rest)
    b += b"".join(struct.pack("<3d", *p) for p in controls)
    b += b"".join(struct.pack("<" + ix, i) for t in tris for i in t)
    b = pad8(b)
    return b + struct.pack("<Q", fnv1a(b))


box = [(x, y, z) for z in (-1.1, 1.1) for y in (-1.1, 1.1) for x in (-1.1, 1.1)]
tet = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]
good = binding([[(0, 0.25), (1, 0.25), (2, 0.25), (3, 0.25)], [(1, 0.5), (11, 0.5)], [(4, 1.0)]],
               [(0.25, 0.25, 0.25), (0.5, 0, 0), (-1.1, -1.1, -1.1)], tet + box, True, [(0, 1, 2)])
put("binding", "corners_tri", good)
put("binding", "no_corners", binding([[(0, 0.5), (3, 0.5)]], [(0, 0, 0.5)], tet, False))
put("binding", "bad_checksum", good[:-1] + bytes([good[-1] ^ 1]))
put("binding", "truncated", good[:len(good) // 2])
put("binding", "bad_row_sum", binding([[(0, 0.5), (3, 0.25)]], [(0, 0, 0.5)], tet, False))
put("binding", "bad_col_order", binding([[(3, 0.5), (0, 0.5)]], [(0, 0, 0.5)], tet, False))
put("binding", "bad_nan", binding([[(0, 1.0)]], [(math.nan, 0, 0)], tet, False))
put("binding", "header_only", b"DFFDBIND" + struct.pack("<IIIIIIII", 1, 0, 0, 0, 0, 0, 0, 0) + b"\0" * 16)

# --- geometry: byte 0 mode, byte 1 scale exponent / 8, byte 2 offset, then points


def geo_int16(mode, pts, scale=0, offset=0):
    return bytes([mode, scale & 0xFF, offset & 0xFF]) + b"".join(struct.pack("<3h", *p) for p in pts)


def geo_f64(mode, pts):
    return bytes([mode | 1, 0, 0]) + b"".join(struct.pack("<3d", *p) for p in pts)


grid = [(x, y, z) for x in (-2, 0, 2) for y in (-2, 0, 2) for z in (-2, 0, 2)]
put("geometry", "grid27", geo_int16(0, grid))
put("geometry", "grid27_nocorners", geo_int16(2 | (3 << 2), [(0, 0, 0), (1, 1, 1), (0, 1, 0), (1, 0, 1)] + grid))
put("geometry", "tetra_inside",
    geo_int16(0, [(1, 1, 1), (0, 0, 0), (100, 0, 0), (0, 100, 0), (0, 0, 100), (30, 30, 30)]))
put("geometry", "coplanar", geo_int16(4, [(x, y, 0) for x in range(4) for y in range(4)]))
put("geometry", "duplicates", geo_int16(0, [(5, 5, 5)] * 3 + [(0, 0, 0), (9, 0, 0), (0, 9, 0), (0, 0, 9), (5, 5, 5)]))
put("geometry", "tiny_far", geo_int16(8, grid, scale=-120, offset=100))
put("geometry", "huge", geo_int16(8, grid, scale=120, offset=-3))
sphere = [(int(1000 * math.cos(a) * math.sin(b)), int(1000 * math.sin(a) * math.sin(b)), int(1000 * math.cos(b)))
          for a in [0.3 * i for i in range(10)] for b in [0.3 * j + 0.1 for j in range(10)]]
put("geometry", "sphere", geo_int16(4 << 2, [(0, 0, 0)] + sphere))
put("geometry", "doubles", geo_f64(4, [(0.1, 0.2, 0.3), (0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 1)]))
put("geometry", "doubles_nan", geo_f64(0, [(0.1, 0.2, 0.3), (0, 0, 0), (math.nan, 0, 0), (0, 1, 0), (0, 0, 1)]))
put("geometry", "doubles_inf", geo_f64(0, [(0.1, 0.2, 0.3), (0, 0, 0), (math.inf, 0, 0), (0, 1, 0), (0, 0, 1)]))
put("geometry", "doubles_extreme", geo_f64(0, [(1e-300, 0, 0), (0, 0, 0), (1e308, 0, 0), (0, -1e308, 0),
                                                 (0, 0, 1e308), (5e-324, 5e-324, 0)]))
put("geometry", "doubles_near", geo_f64(0, [(1 + 2**-52 * i, 1 + 2**-51 * (i % 3), 1 + 2**-50 * (i % 5))
                                              for i in range(12)]))
# bit 5 of the mode: sign and mantissa kept, the exponent brought near 1 (general position)
put("geometry", "tame", bytes([1 | 32 | (2 << 2), 0, 0]) +
    b"".join(struct.pack("<3d", math.sin(i), math.cos(3 * i), math.sin(7 * i + 1)) for i in range(40)))
put("geometry", "tame_nocorners", bytes([1 | 2 | 32, 0, 0]) +
    b"".join(struct.pack("<3d", math.sin(i), math.cos(3 * i), math.sin(7 * i + 1)) for i in range(12)))
# --- pnm (dffd texture --images): the four formats, 8 and 16 bits, comments, and refusals
put("pnm", "p2", "P2\n# grey\n3 2\n255\n0 128 255\n1 2 3\n")
put("pnm", "p3", "P3 2 1 65535 0 1 2 65535 300 7\n")
put("pnm", "p5", b"P5\n2 2\n255\n\x00\x7f\x80\xff")
put("pnm", "p6_16", b"P6 1 2 1023\n" + struct.pack(">6H", 0, 1023, 512, 1, 2, 3))
put("pnm", "p5_comments", b"P5#c\n#d\n 2#e\n1\n#f\n255\t\x01\x02trailing")
put("pnm", "bad_truncated", b"P6\n4 4\n255\n\x01\x02\x03")
put("pnm", "bad_sample", "P2 2 1 10 3 11\n")
put("pnm", "bad_huge", "P5 40000 40000 255\n")
put("pnm", "bad_maxval", "P5 1 1 65536\n\x00\x00")
put("pnm", "bad_magic", "P4 1 1\n\x00")
put("pnm", "bad_no_space", b"P5 1 1 255#c\n\x00")

# --- image lists
put("image_list", "list", "# views\nimg/front.ppm\n\n  side.pgm  \n/abs/top.ppm\n# end\n")
put("image_list", "list_bom_crlf", b"\xef\xbb\xbfa.ppm\r\nb c.ppm\r\n")
put("image_list", "list_hash", "a#b.ppm\n #not a comment?\n")
put("image_list", "list_empty", "# nothing\n\n")
put("image_list", "list_control", "a.ppm\nb\x01.ppm\n")
put("image_list", "list_utf8", "caf\xc3\xa9.ppm\n\xff\xfe.pgm\n".encode("latin-1"))

# --- png and jpeg (libpng, libjpeg): the good and bad images of the bad-input corpus, and PNGs of
# the colour types and depths the project's encoder does not write (filter 0 rows, zlib here).
def png_raw(w, h, depth, colour, rows, plte=None):
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    body = chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, 0))
    if plte:
        body += chunk(b"PLTE", plte)
    return b"\x89PNG\r\n\x1a\n" + body + chunk(b"IDAT", zlib.compress(b"".join(b"\0" + r for r in rows))) + \
        chunk(b"IEND", b"")


put("png", "grey1", png_raw(9, 2, 1, 0, [b"\xaa\x80", b"\x55\x00"]))
put("png", "grey16", png_raw(2, 1, 16, 0, [b"\x12\x34\xff\xff"]))
put("png", "grey_alpha", png_raw(2, 1, 8, 4, [b"\x10\x20\x30\x40"]))
put("png", "rgba16", png_raw(1, 1, 16, 6, [bytes(range(8))]))
put("png", "palette2", png_raw(3, 1, 2, 3, [b"\x1b"], plte=b"\x00\x00\x00\xff\x00\x00\x00\xff\x00"))
for sub in ("good", "bad"):
    d = os.path.join(ROOT, "tests", "bad_input", sub)
    for fn in sorted(os.listdir(d)):
        for target, ext in (("png", ".png"), ("jpeg", ".jpg")):
            if fn.endswith(ext):
                with open(os.path.join(d, fn), "rb") as f:
                    put(target, sub + "_" + fn, f.read())
print("seeds in", OUT)
