#!/usr/bin/env python3
"""Writes the bad-input corpus of tests/bad_input_test.sh (see README.md here).

    python3 tests/bad_input/make_corpus.py BUILD/dffd

Every file is small and written from the code below, so the corpus can be read and regenerated.
The binding files start from a binding frozen by the dffd given (good/model.bind); the rest does
not need it. Files are written only when their content changes.
"""
import base64
import math
import os
import struct
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
BOM = b"\xef\xbb\xbf"
written = []


def put(rel, data):
    if isinstance(data, str):
        data = data.encode("utf-8")
    path = os.path.join(HERE, rel)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    if os.path.exists(path) and open(path, "rb").read() == data:
        return
    with open(path, "wb") as f:
        f.write(data)
    written.append(rel)


def num(v):
    return repr(float(v)) if v != int(v) else str(int(v))


# --------------------------------------------------------------------------------------------
# The good inputs: a unit icosphere (42 vertices, 80 triangles), an enclosing icosahedron as
# the control mesh, points near the sphere, and the side files that go with them.

def icosahedron(radius):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2),
         (10, 7, 6), (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5),
         (2, 4, 11), (6, 2, 10), (8, 6, 7), (9, 8, 1)]
    s = radius / math.sqrt(1 + t * t)
    return [tuple(round(c * s, 6) for c in p) for p in v], f


def icosphere():
    v, f = icosahedron(1.0)
    v = [list(p) for p in v]
    mid = {}

    def midpoint(a, b):
        key = (min(a, b), max(a, b))
        if key not in mid:
            p = [(v[a][k] + v[b][k]) / 2 for k in range(3)]
            n = math.sqrt(sum(c * c for c in p))
            v.append([round(c / n, 6) for c in p])
            mid[key] = len(v) - 1
        return mid[key]

    out = []
    for a, b, c in f:
        ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
        out += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
    return [tuple(p) for p in v], out


def obj_text(v, f):
    s = "# dffd bad-input corpus\n"
    s += "".join("v %s %s %s\n" % tuple(num(c) for c in p) for p in v)
    s += "".join("f %d %d %d\n" % (a + 1, b + 1, c + 1) for a, b, c in f)
    return s


def off_text(v, f):
    s = "OFF\n# dffd bad-input corpus\n%d %d 0\n" % (len(v), len(f))
    s += "".join("%s %s %s\n" % tuple(num(c) for c in p) for p in v)
    s += "".join("3 %d %d %d\n" % t for t in f)
    return s


def ply_ascii_text(v, f):
    s = ("ply\nformat ascii 1.0\ncomment dffd bad-input corpus\nelement vertex %d\nproperty float x\n"
         "property float y\nproperty float z\nelement face %d\nproperty list uchar int vertex_indices\n"
         "end_header\n" % (len(v), len(f)))
    s += "".join("%s %s %s\n" % tuple(num(c) for c in p) for p in v)
    s += "".join("3 %d %d %d\n" % t for t in f)
    return s


def ply_binary(v, f, fmt="binary_little_endian", vtype="float", nv=None, nf=None, itype="int", ctype="uchar",
               extra=b""):
    """Binary PLY; nv / nf override the declared counts."""
    e = "<" if "little" in fmt else ">"
    head = ("ply\nformat %s 1.0\nelement vertex %d\nproperty %s x\nproperty %s y\nproperty %s z\n"
            "element face %d\nproperty list %s %s vertex_indices\nend_header\n"
            % (fmt, len(v) if nv is None else nv, vtype, vtype, vtype, len(f) if nf is None else nf, ctype, itype))
    code = {"float": "f", "double": "d"}[vtype]
    icode = {"int": "i", "uint": "I", "uchar": "B", "char": "b", "float": "f"}
    body = b"".join(struct.pack(e + code * 3, *p) for p in v)
    for t in f:
        body += struct.pack(e + icode[ctype], len(t)) + b"".join(struct.pack(e + icode[itype], i) for i in t)
    return head.encode() + body + extra


def fnv1a(data):
    h = 1469598103934665603
    for b in data:
        h ^= b
        h = (h * 1099511628211) & 0xFFFFFFFFFFFFFFFF
    return h


def rechecksum(b):
    return b[:-8] + struct.pack("<Q", fnv1a(b[:-8]))


# --------------------------------------------------------------------------------------------
# Images (dffd texture --images) and vertex colours (dffd render --colors).

def pnm(magic, w, h, maxval, samples, comment=""):
    """A Netpbm image: P5/P6 raw (1 or 2 bytes a sample), P2/P3 plain."""
    head = "P%s\n%s%d %d\n%d\n" % (magic, comment, w, h, maxval)
    if magic in ("2", "3"):
        per = len(samples) // h
        rows = [" ".join(str(v) for v in samples[r * per:(r + 1) * per]) for r in range(h)]
        return (head + "\n".join(rows) + "\n").encode()
    fmt = ">%dH" % len(samples) if maxval >= 256 else "%dB" % len(samples)
    return head.encode() + struct.pack(fmt, *samples)


def png(w, h, rgb):
    """A PNG file (8-bit RGB), for the case of a PNG given where a PGM or PPM is read."""
    import zlib

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)
    raw = b"".join(b"\0" + bytes(rgb[3 * w * y:3 * w * (y + 1)]) for y in range(h))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0)) +
            chunk(b"IDAT", zlib.compress(raw)) + chunk(b"IEND", b""))


# A 16 x 12 baseline RGB JPEG (quality 90, a smooth pattern), written once by libjpeg's encoder
# (jpeg_set_quality 90, no progression): the start of the JPEG cases.
JPEG_16x12 = base64.b64decode(
    "/9j/4AAQSkZJRgABAQAAAQABAAD/2wBDAAMCAgMCAgMDAwMEAwMEBQgFBQQEBQoHBwYIDAoMDAsKCwsNDhIQDQ4RDgsLEBYQ"
    "ERMUFRUVDA8XGBYUGBIUFRT/2wBDAQMEBAUEBQkFBQkUDQsNFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQUFBQU"
    "FBQUFBQUFBQUFBQUFBT/wAARCAAMABADASIAAhEBAxEB/8QAHwAAAQUBAQEBAQEAAAAAAAAAAAECAwQFBgcICQoL/8QAtRAA"
    "AgEDAwIEAwUFBAQAAAF9AQIDAAQRBRIhMUEGE1FhByJxFDKBkaEII0KxwRVS0fAkM2JyggkKFhcYGRolJicoKSo0NTY3ODk6"
    "Q0RFRkdISUpTVFVWV1hZWmNkZWZnaGlqc3R1dnd4eXqDhIWGh4iJipKTlJWWl5iZmqKjpKWmp6ipqrKztLW2t7i5usLDxMXG"
    "x8jJytLT1NXW19jZ2uHi4+Tl5ufo6erx8vP09fb3+Pn6/8QAHwEAAwEBAQEBAQEBAQAAAAAAAAECAwQFBgcICQoL/8QAtREA"
    "AgECBAQDBAcFBAQAAQJ3AAECAxEEBSExBhJBUQdhcRMiMoEIFEKRobHBCSMzUvAVYnLRChYkNOEl8RcYGRomJygpKjU2Nzg5"
    "OkNERUZHSElKU1RVVldYWVpjZGVmZ2hpanN0dXZ3eHl6goOEhYaHiImKkpOUlZaXmJmaoqOkpaanqKmqsrO0tba3uLm6wsPE"
    "xcbHyMnK0tPU1dbX2Nna4uPk5ebn6Onq8vP09fb3+Pn6/9oADAMBAAIRAxEAPwCT9nfwX/Z9hFP5O4oBgY7nAH4ZNZH7Sni6"
    "4ufFP9kWJVrXRVXTLWS3dXAuZVD3Em5cMrKFEe3LbXhzgZYD1vwzd/8ACJfD3UNXs4YpLjTtOur+KOcExtJFCWUNgg4z1AI6"
    "18t2fmat4y0o3s8t272/2p5J23yPLJI3mOzHli21ckn+ZraslnvGzpVV7mCgkk+s6iU5SX/bvLHXzMeGP+EjJMfnsP4kUqcO"
    "8ZVLxcr9OWKlbzfTc//Z")


def jpeg_patch_sof(data, height=None, width=None, precision=None):
    """The JPEG with its SOF0 segment's precision or size replaced."""
    i = data.index(b"\xff\xc0")
    b = bytearray(data)
    if precision is not None:
        b[i + 4] = precision
    if height is not None:
        b[i + 5:i + 7] = struct.pack(">H", height)
    if width is not None:
        b[i + 7:i + 9] = struct.pack(">H", width)
    return bytes(b)


def png_chunks(w, h, raw, depth=8, colour=2, bad_crc=False, idat=None):
    """A PNG from its IHDR fields and raw (filtered) rows; idat replaces the zlib stream."""
    import zlib

    def chunk(kind, data, broken=False):
        crc = zlib.crc32(kind + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", crc ^ (1 if broken else 0))
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, depth, colour, 0, 0, 0), bad_crc) +
            chunk(b"IDAT", idat if idat is not None else zlib.compress(raw)) + chunk(b"IEND", b""))


def ply_colour_text(v, f, types=("uchar", "uchar", "uchar"), colours=None, list_red=False):
    """Ascii PLY with red, green, blue vertex properties of the given types (None: left out)."""
    s = ("ply\nformat ascii 1.0\ncomment dffd bad-input corpus\nelement vertex %d\nproperty float x\n"
         "property float y\nproperty float z\n" % len(v))
    for name, t in zip(("red", "green", "blue"), types):
        if t is None:
            continue
        s += ("property list uchar %s %s\n" if list_red and name == "red" else "property %s %s\n") % (t, name)
    s += "element face %d\nproperty list uchar int vertex_indices\nend_header\n" % len(f)
    for i, p in enumerate(v):
        c = colours[i] if colours else ((i * 37) % 256, (i * 91) % 256, (i * 53) % 256)
        vals = [str(x) for x, t in zip(c, types) if t is not None]
        if list_red:
            vals[0] = "1 " + vals[0]
        s += "%s %s %s %s\n" % (num(p[0]), num(p[1]), num(p[2]), " ".join(vals))
    s += "".join("3 %d %d %d\n" % t for t in f)
    return s


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: make_corpus.py DFFD_BINARY")
    dffd = sys.argv[1]
    V, F = icosphere()
    assert len(V) == 42 and len(F) == 80
    CV, CF = icosahedron(1.4)

    model = obj_text(V, F)
    put("good/model.obj", model)
    put("good/control.obj", obj_text(CV, CF))
    put("good/model.off", off_text(V, F))
    put("good/model_ascii.ply", ply_ascii_text(V, F))
    put("good/model_binary.ply", ply_binary(V, F))
    # Points near the sphere (radius 1.05), on a golden-angle spiral.
    pts = "# dffd bad-input corpus: 300 points near the unit sphere\n"
    for i in range(300):
        z = 1 - 2 * (i + 0.5) / 300
        r = math.sqrt(1 - z * z)
        a = i * math.pi * (3 - 5 ** 0.5)
        pts += "%.6f %.6f %.6f\n" % (1.05 * r * math.cos(a), 1.05 * r * math.sin(a), 1.05 * z)
    put("good/points.xyz", pts)
    put("good/disp.txt", "# control index, displacement\n0 0.1 0 0\n5 0 0.05 -0.02\n")
    # 3D landmarks: four vertices moved by a rotation of 30 degrees about z, scale 1.1, shift.
    c30, s30 = math.cos(math.pi / 6), math.sin(math.pi / 6)

    def moved(p):
        return (1.1 * (c30 * p[0] - s30 * p[1]) + 0.5, 1.1 * (s30 * p[0] + c30 * p[1]) - 0.25, 1.1 * p[2] + 2)

    lm = "# model vertex, target position\n"
    for k in (0, 3, 8, 17, 30):
        lm += "%d %.9f %.9f %.9f\n" % ((k,) + moved(V[k]))
    put("good/lm3.txt", lm)
    # One camera 10 units in front (along +z) with f = 500 px, centre (320, 240); picks of 6
    # vertices of the moved model.
    P = [500, 0, 320, 320 * 10, 0, 500, 240, 240 * 10, 0, 0, 1, 10]
    put("good/cams.txt", "# 3x4 projection, row-major\n" + " ".join(str(x) for x in P) + "\n")
    obs = "# model vertex, camera, pixel\n"
    for k in (0, 5, 9, 13, 21, 33):
        q = (0.9 * V[k][0] + 0.1, 0.9 * V[k][1], 0.9 * V[k][2] + 0.2)
        w = P[8] * q[0] + P[9] * q[1] + P[10] * q[2] + P[11]
        u = (P[0] * q[0] + P[1] * q[1] + P[2] * q[2] + P[3]) / w
        vv = (P[4] * q[0] + P[5] * q[1] + P[6] * q[2] + P[7]) / w
        obs += "%d 0 %.6f %.6f\n" % (k, u, vv)
    put("good/obs2d.txt", obs)
    names = ["eye_l", "eye_r", "nose", "chin", "ear"]
    pp_model = '<!DOCTYPE PickedPoints>\n<PickedPoints>\n <DocumentData/>\n'
    pp_target = '<PickedPoints>\n'
    for name, k in zip(names, (0, 3, 8, 17, 30)):
        p, q = V[k], moved(V[k])
        pp_model += ' <point x="%.6f" y="%.6f" z="%.6f" active="1" name="%s"/>\n' % (p[0], p[1], p[2], name)
        pp_target += ' <point name="%s" x="%.9f" y="%.9f" z="%.9f"/>\n' % (name, q[0], q[1], q[2])
    pp_model += "</PickedPoints>\n"
    pp_target += "</PickedPoints>\n"
    put("good/model.pp", pp_model)
    put("good/target.pp", pp_target)

    # ----------------------------------------------------------------------------------------
    # Accepted: CRLF line ends, a UTF-8 BOM, and both, on every text format.
    texts = {"model.obj": model, "model.off": off_text(V, F), "model_ascii.ply": ply_ascii_text(V, F),
             "points.xyz": pts, "disp.txt": open(os.path.join(HERE, "good/disp.txt")).read(), "lm3.txt": lm,
             "cams.txt": open(os.path.join(HERE, "good/cams.txt")).read(), "obs2d.txt": obs,
             "model.pp": pp_model, "target.pp": pp_target}
    for name, text in texts.items():
        stem, ext = os.path.splitext(name)
        crlf = text.replace("\n", "\r\n").encode()
        put("accept/%s_crlf%s" % (stem, ext), crlf)
        put("accept/%s_bom%s" % (stem, ext), BOM + text.encode())
        put("accept/%s_bom_crlf%s" % (stem, ext), BOM + crlf)

    # ----------------------------------------------------------------------------------------
    # Bad meshes and point files.
    quad = "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\n"
    T4 = [(0, 0, 0), (1, 0, 0), (0, 1, 0), (0, 0, 1)]  # a tetrahedron's corners (not coplanar)
    garbage = bytes((i * 73 + 41) * (i + 7) % 256 for i in range(300))
    b = {
        # OBJ
        "obj_truncated.obj": quad + "f 1 2 3\nv 0 1",
        "obj_face_range.obj": quad + "f 1 2 9\n",
        "obj_face_negative.obj": quad + "f -1 -2 -9\n",
        "obj_face_zero.obj": quad + "f 0 1 2\n",
        "obj_face_first.obj": "f 1 2 3\n" + quad,
        "obj_face_short.obj": quad + "f 1 2\n",
        "obj_face_junk.obj": quad + "f 1 2 x\n",
        "obj_face_huge.obj": quad + "f 1 2 99999999999999999999\n",
        "obj_nan.obj": quad + "v nan 0 0\nf 1 2 5\n",
        "obj_inf.obj": quad + "v 0 -inf 0\nf 1 2 5\n",
        "obj_overflow.obj": quad + "v 0 0 1e999\nf 1 2 5\n",
        "obj_number_junk.obj": "v 1.0abc 0 0\n" + quad + "f 1 2 3\n",
        "obj_keyword.obj": quad + "vx 1 2 3\nf 1 2 3\n",
        "obj_control_byte.obj": quad + "f 1 2 3\x01\n",
        "obj_bad_utf8.obj": (quad + "# caf").encode() + b"\xe9\nf 1 2 3\n",
        "obj_no_vertices.obj": "# only a comment\ng group\n",
        "obj_empty.obj": "",
        "obj_bom_only.obj": BOM,
        "obj_binary.obj": garbage,
        # OFF
        "off_truncated.off": "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 0\n",
        "off_truncated_faces.off": "OFF\n4 2 0\n" + quad.replace("v ", "") + "3 0 1 2\n",
        "off_huge_counts.off": "OFF\n2147483648 2147483648 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
        "off_face_range.off": "OFF\n4 1 0\n" + quad.replace("v ", "") + "3 0 1 4\n",
        "off_face_negative.off": "OFF\n4 1 0\n" + quad.replace("v ", "") + "3 0 -1 2\n",
        "off_face_count.off": "OFF\n4 1 0\n" + quad.replace("v ", "") + "3 0 1\n",
        "off_nan.off": "OFF\n4 1 0\n0 0 0\n1 nan 0\n0 1 0\n0 0 1\n3 0 1 2\n",
        "off_header.off": "OFX\n4 1 0\n" + quad.replace("v ", "") + "3 0 1 2\n",
        "off_variant.off": "4OFF\n4 1 0\n" + quad.replace("v ", "") + "3 0 1 2\n",
        "off_binary.off": b"OFF BINARY\n" + garbage[:64],
        "off_extra.off": "OFF\n4 1 0\n" + quad.replace("v ", "") + "3 0 1 2\n3 0 1 3\n",
        "off_no_counts.off": "OFF\n",
        "off_negative_count.off": "OFF\n-4 1 0\n" + quad.replace("v ", "") + "3 0 1 2\n",
        "off_empty.off": "",
        "off_bom_only.off": BOM,
        # PLY, ascii
        "ply_ascii_truncated.ply": ply_ascii_text(T4, [(0, 1, 2)])[:-8],
        "ply_ascii_count_mismatch.ply": ply_ascii_text(T4, [(0, 1, 2)]).replace("element vertex 4", "element vertex 5"),
        "ply_ascii_huge_counts.ply": ply_ascii_text(T4, [(0, 1, 2)]).replace("element vertex 4",
                                                                                 "element vertex 2147483648"),
        "ply_ascii_face_range.ply": ply_ascii_text(T4, [(0, 1, 7)]),
        "ply_ascii_nan.ply": ply_ascii_text(T4, [(0, 1, 2)]).replace("end_header\n0 0 0", "end_header\nnan 0 0"),
        "ply_ascii_short_face.ply": ply_ascii_text(T4, [(0, 1, 2)]).replace("3 0 1 2", "2 0 1"),
        "ply_ascii_extra.ply": ply_ascii_text(T4, [(0, 1, 2)]) + "3 0 1 3\n",
        "ply_no_end_header.ply": "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n",
        "ply_bad_format.ply": ply_ascii_text(T4, [(0, 1, 2)]).replace("format ascii", "format binary_middle_endian"),
        "ply_bad_version.ply": ply_ascii_text(T4, [(0, 1, 2)]).replace("ascii 1.0", "ascii 2.0"),
        "ply_no_vertex.ply": "ply\nformat ascii 1.0\nelement face 1\nproperty list uchar int vertex_indices\n"
                             "end_header\n3 0 1 2\n",
        "ply_no_x.ply": ply_ascii_text(T4, [(0, 1, 2)]).replace("property float x\n", "property float w\n"),
        "ply_float_index.ply": ply_ascii_text(T4, [(0, 1, 2)]).replace("uchar int", "uchar float"),
        "ply_header_only.ply": "ply\n",
        "ply_not_ply.ply": "plx\nformat ascii 1.0\nend_header\n",
        "ply_empty.ply": "",
        "ply_bom_only.ply": BOM,
        # PLY, binary
        "ply_bin_truncated.ply": ply_binary(T4, [(0, 1, 2)])[:-20],
        "ply_bin_huge_counts.ply": ply_binary(T4, [(0, 1, 2)], nv=2147483648, nf=2147483648),
        "ply_bin_nan.ply": ply_binary([V[0], (float("nan"), 0, 0), V[2], V[3]], [(0, 1, 2)]),
        "ply_bin_inf.ply": ply_binary([V[0], V[1], (0, float("inf"), 0), V[3]], [(0, 1, 2)], vtype="double"),
        "ply_bin_face_range.ply": ply_binary(T4, [(0, 1, 99)]),
        "ply_bin_negative_index.ply": ply_binary(T4, [(0, -1, 2)]),
        "ply_bin_negative_count.ply": ply_binary(T4, [(0, 1, 2)], ctype="char")[:-13]
        + struct.pack("<b", -3) + struct.pack("<3i", 0, 1, 2),
        "ply_bin_huge_list.ply": ply_binary(T4, [(0, 1, 2)], ctype="uint")[:-16]
        + struct.pack("<I", 0xFFFFFFFF) + struct.pack("<3i", 0, 1, 2),
        "ply_bin_trailing.ply": ply_binary(T4, [(0, 1, 2)], extra=b"\x07\x07\x07\x07"),
        "ply_be_truncated.ply": ply_binary(T4, [(0, 1, 2)], fmt="binary_big_endian")[:-7],
        "ply_bin_garbage_header.ply": b"ply\n" + garbage,
        # xyz
        "xyz_truncated.xyz": "0 0 0\n1 0 0\n0 1",
        "xyz_nan.xyz": "0 0 0\n1 0 0\n0 NaN 0\n0 0 1\n",
        "xyz_inf.xyz": "0 0 0\n1 0 0\n0 1 0\ninf 0 1\n",
        "xyz_overflow.xyz": "0 0 0\n1 0 0\n0 1 0\n0 0 -1e400\n",
        "xyz_number_junk.xyz": "0 0 0\n1 0 0\n0 1 0x\n0 0 1\n",
        "xyz_column_junk.xyz": "0 0 0\n1 0 0\n0 1 0 red\n0 0 1\n",
        "xyz_control_byte.xyz": "0 0 0\n1 0\x02 0\n0 1 0\n0 0 1\n",
        "xyz_bad_utf8.xyz": b"0 0 0\n1 0 0\n0 1 0 # \xc3\x28\n0 0 1\n",
        "xyz_comments_only.xyz": "# nothing here\n\n# really\n",
        "xyz_empty.xyz": "",
        "xyz_bom_only.xyz": BOM,
        "xyz_binary.xyz": garbage,
        # no recognised extension
        "garbage.bin": garbage,
        "words.dat": "hello world\nthis is not geometry\n",
        "empty.dat": "",
    }
    for name, data in b.items():
        put("bad/" + name, data)
    # Meshes that are good point sets but no meshes (no triangles).
    put("bad/mesh_obj_no_faces.obj", quad)
    put("bad/mesh_off_no_faces.off", "OFF\n4 0 0\n" + quad.replace("v ", ""))
    put("bad/mesh_ply_no_faces.ply", ply_ascii_text(T4, []))

    # ----------------------------------------------------------------------------------------
    # Side files of deform, align and fit.
    side = {
        "disp_fields.txt": "0 0.1 0\n",
        "disp_index.txt": "first 0.1 0 0\n",
        "disp_negative.txt": "-1 0.1 0 0\n",
        "disp_range.txt": "0 0.1 0 0\n20 0 0 0\n",
        "disp_twice.txt": "3 0.1 0 0\n3 0 0.1 0\n",
        "disp_nan.txt": "3 nan 0 0\n",
        "disp_inf.txt": "3 0 inf 0\n",
        "disp_overflow.txt": "3 0 0 1e999\n",
        "disp_control_byte.txt": "3 0.1\x01 0 0\n",
        "disp_binary.txt": garbage,
        "lm3_fields.txt": "0 1 2\n",
        "lm3_nan.txt": "0 1 nan 2\n3 0 0 0\n8 1 1 1\n",
        "lm3_range.txt": "0 0 0 0\n3 1 0 0\n42 0 1 0\n",
        "lm3_twice.txt": "0 0 0 0\n3 1 0 0\n0 0 1 0\n",
        "lm3_negative.txt": "-1 0 0 0\n3 1 0 0\n8 0 1 0\n",
        "lm3_few.txt": "0 0 0 0\n3 1 0 0\n",
        "lm3_empty.txt": "# no pairs\n",
        "lm3_control_byte.txt": "0 0 0 0\n3 1\x1b 0 0\n8 0 1 0\n",
        "obs2d_fields.txt": "0 0 100\n",
        "obs2d_nan.txt": "0 0 100 nan\n5 0 1 1\n9 0 2 2\n13 0 3 3\n",
        "obs2d_vertex_range.txt": "0 0 100 100\n5 0 1 1\n9 0 2 2\n99 0 3 3\n",
        "obs2d_camera_range.txt": "0 0 100 100\n5 1 1 1\n9 0 2 2\n13 0 3 3\n",
        "obs2d_twice.txt": "0 0 100 100\n5 0 1 1\n9 0 2 2\n5 0 3 3\n",
        "obs2d_control_byte.txt": "0 0 100 100\n5 0\x7f 1 1\n9 0 2 2\n13 0 3 3\n",
        "obs2d_few.txt": "0 0 100 100\n5 0 1 1\n9 0 2 2\n",
        "cams_fields.txt": "500 0 320 3200 0 500 240 2400 0 0 1\n",
        "cams_nan.txt": "500 0 320 3200 0 500 240 2400 0 0 nan 10\n",
        "cams_singular.txt": "500 0 320 3200 500 0 320 3200 0 0 1 10\n",
        "cams_empty.txt": "",
        "cams_comments_only.txt": "# no camera\n",
        "cams_control_byte.txt": "500 0 320 3200 0 500 240 2400 0 0 1 10\x00\n",
        "pp_unterminated.pp": pp_target.replace("</PickedPoints>\n", ""),
        "pp_mismatch.pp": pp_target.replace("</PickedPoints>", "</PickedPoint>"),
        "pp_wrong_root.pp": pp_target.replace("PickedPoints", "Points"),
        "pp_no_root.pp": "<?xml version=\"1.0\"?>\n<!-- nothing -->\n",
        "pp_nan.pp": pp_target.replace('x="', 'x="nan', 1),
        "pp_missing_name.pp": pp_target.replace(' name="nose"', ""),
        "pp_duplicate_name.pp": pp_target.replace('name="chin"', 'name="nose"'),
        "pp_entity.pp": pp_target.replace('name="ear"', 'name="&ear;"'),
        "pp_two_roots.pp": pp_target + "<PickedPoints/>\n",
        "pp_text.pp": "this is not xml\n",
        "pp_unquoted.pp": pp_target.replace('name="eye_l"', "name=eye_l"),
        "pp_unmatched.pp": pp_target.replace('name="ear"', 'name="elbow"'),
        "pp_empty.pp": "",
        "pp_binary.pp": garbage,
    }
    for name, data in side.items():
        put("bad/" + name, data)

    # ----------------------------------------------------------------------------------------
    # Images, image lists and colours. Two good views of the model (16 x 12 pixels): an 8-bit
    # PPM and a 16-bit PGM, listed in good/images.txt, with a camera each in good/view_cams.txt
    # (10 units in front, f = 50 px); a PLY model with colours for render --colors.
    W, H = 16, 12
    rgb = [(x * 16 + c * 40) % 256 if c < 2 else (y * 20) % 256 for y in range(H) for x in range(W) for c in range(3)]
    put("good/view.ppm", pnm("6", W, H, 255, rgb, "# dffd bad-input corpus\n"))
    put("good/view16.pgm", pnm("5", W, H, 65535, [(x * 4000 + y * 300) % 65536 for y in range(H) for x in range(W)]))
    put("good/view.png", png(W, H, rgb))  # view.ppm's pixels as PNG: the same texture, bit for bit
    put("good/view.jpg", JPEG_16x12)     # a JPEG of the view's size
    images = "# the views of the model, relative to this list\nview.ppm\nview16.pgm\n"
    put("good/images.txt", images)
    cam = [50, 0, -7.5, 7.5 * 10, 0, -50, -5.5, 5.5 * 10, 0, 0, -1, 10]
    put("good/view_cams.txt", "# one camera per image\n" + (" ".join(num(x) for x in cam) + "\n") * 2)
    put("good/model_colors.ply", ply_colour_text(V, F))
    accepted_list = images.replace("view", "../good/view")
    put("accept/images_crlf.txt", accepted_list.replace("\n", "\r\n"))
    put("accept/images_bom.txt", BOM + accepted_list.encode())
    put("accept/images_bom_crlf.txt", BOM + accepted_list.replace("\n", "\r\n").encode())

    img = {
        "img_empty.ppm": b"",
        "img_magic_only.ppm": b"P6",
        "img_text.pgm": b"hello, not an image\n",
        "img_garbage.ppm": garbage,
        "img_bad_magic_p4.pbm": b"P4\n8 2\n\x0f\xf0",
        "img_bad_magic_p7.pam": b"P7\nWIDTH 1\nHEIGHT 1\nDEPTH 3\nMAXVAL 255\nTUPLTYPE RGB\nENDHDR\n\x01\x02\x03",
        # PNG (libpng) and JPEG (libjpeg): truncated, oversized, the wrong depth, lying headers,
        # broken checksums and streams.
        "img_png_truncated.png": png(8, 8, [(i * 37) % 256 for i in range(192)])[:60],
        "img_png_huge.png": png_chunks(40000, 10, b"\0" * 10),
        "img_png_huge_pixels.png": png_chunks(32768, 32768, b"\0" * 10),
        "img_png_lying.png": png_chunks(3000, 3000, b"\0" * 100),
        "img_png_bad_crc.png": png_chunks(2, 2, b"\0" + b"\x10" * 6 + b"\0" + b"\x20" * 6, bad_crc=True),
        "img_png_depth.png": png_chunks(2, 2, b"\0" * 14, depth=3),
        "img_png_depth_rgb4.png": png_chunks(2, 2, b"\0" * 14, depth=4, colour=2),
        "img_png_bad_zlib.png": png_chunks(2, 2, b"", idat=b"\x78\x9c" + garbage[:40]),
        "img_png_short_rows.png": png_chunks(4, 4, b"\0" + b"\x11" * 12),
        "img_png_signature_only.png": b"\x89PNG\r\n\x1a\n",
        "img_jpeg_truncated.jpg": JPEG_16x12[:len(JPEG_16x12) // 2],
        "img_jpeg_huge.jpg": jpeg_patch_sof(JPEG_16x12, height=40000, width=40000),
        "img_jpeg_lying.jpg": jpeg_patch_sof(JPEG_16x12, height=4000, width=4000),
        "img_jpeg_depth.jpg": jpeg_patch_sof(JPEG_16x12, precision=12),
        "img_jpeg_zero.jpg": jpeg_patch_sof(JPEG_16x12, height=0),
        "img_jpeg_soi_only.jpg": b"\xff\xd8\xff",
        "img_jpeg_garbage.jpg": b"\xff\xd8\xff" + garbage[:200],
        "img_no_space_magic.pgm": b"P52 2 255\n\x01\x02\x03\x04",
        "img_width_junk.ppm": b"P6\nabc 4\n255\n",
        "img_width_negative.ppm": b"P6 -4 4 255\n",
        "img_header_truncated.ppm": b"P6\n4 4\n",
        "img_huge_side.ppm": b"P6\n40000 10\n255\n" + garbage,
        "img_huge_pixels.pgm": b"P5 32768 32768 255\n" + garbage,
        "img_zero_width.pgm": b"P5 0 4 255\n",
        "img_maxval_zero.pgm": b"P5 2 2 0\n\x00\x00\x00\x00",
        "img_maxval_big.ppm": b"P6 2 2 65536\n" + b"\x00" * 24,
        "img_no_space_maxval.pgm": b"P5 2 2 255",
        "img_truncated_p6.ppm": b"P6\n4 4\n255\n" + garbage[:20],
        "img_truncated_p5_16.pgm": b"P5\n4 4\n65535\n" + garbage[:20],
        "img_truncated_p2.pgm": b"P2\n3 3\n255\n1 2 3\n4 5\n",
        "img_truncated_p3.ppm": b"P3 3 1 255\n1 2 3 4 5 6 7        \n",
        "img_depth_grey_as_rgb.ppm": b"P6\n4 4\n255\n" + bytes(range(16)),
        "img_depth_8_as_16.pgm": b"P5\n4 4\n65535\n" + bytes(range(16)),
        "img_lying_header.ppm": b"P6\n100 100\n255\n" + bytes(garbage[:300]),
        "img_sample_above.pgm": b"P5 2 2 100\n\x0a\xc8\x03\x04",
        "img_sample_above_16.ppm": b"P6 1 1 1000\n\x03\xe8\xff\xff\x00\x00",
        "img_sample_above_plain.ppm": b"P3 1 1 10\n3 11 2\n",
        "img_plain_junk.pgm": b"P2 2 2 255\n1 2 x 4\n",
    }
    for name, data in img.items():
        put("bad/" + name, data)
    lists = {
        "list_empty.txt": "",
        "list_comments_only.txt": "# no views\n\n   \n",
        "list_control_byte.txt": "../good/view.ppm\nview\x01.ppm\n",
        "list_binary.txt": garbage,
        "list_missing_image.txt": "../good/view.ppm\nno_such_image.ppm\n",
        "list_directory.txt": "../good/view.ppm\n../good\n",
        "list_bad_image.txt": "../good/view.ppm\n# the second view\nimg_truncated_p6.ppm\n",
        "list_too_many.txt": "../good/view.ppm\n../good/view16.pgm\n../good/view.ppm\n",
        "list_too_few.txt": "../good/view.ppm\n",
    }
    for name, data in lists.items():
        put("bad/" + name, data)
    nan = float("nan")
    col = {
        "colors_out_of_range.ply": ply_colour_text(T4, [(0, 1, 2)], ("int", "uchar", "uchar"),
                                                   [(300, 0, 0), (1, 2, 3), (4, 5, 6), (7, 8, 9)]),
        "colors_negative.ply": ply_colour_text(T4, [(0, 1, 2)], ("short", "short", "short"),
                                               [(0, 0, 0), (1, 2, 3), (4, -1, 6), (7, 8, 9)]),
        "colors_nan_ascii.ply": ply_colour_text(T4, [(0, 1, 2)], ("float", "float", "float"),
                                                [(0, 0, 0), (0.5, 1, "nan"), (1, 1, 1), (0, 0, 1)]),
        "colors_list.ply": ply_colour_text(T4, [(0, 1, 2)], list_red=True),
        "colors_partial.ply": ply_colour_text(T4, [(0, 1, 2)], ("uchar", "uchar", None)),
        "colors_none.ply": ply_ascii_text(T4, [(0, 1, 2)]),
        "colors_obj.obj": "v 0 0 0 1 0 0\nv 1 0 0 0 1 0\nv 0 1 0 0 0 1\nv 0 0 1 1 1 1\nf 1 2 3\n",
        "colors_off.off": "COFF\n4 1 0\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n0 1 0 0 0 255 255\n"
                          "0 0 1 9 9 9 255\n3 0 1 2\n",
    }
    head = ("ply\nformat binary_little_endian 1.0\nelement vertex 4\nproperty float x\nproperty float y\n"
            "property float z\nproperty float red\nproperty float green\nproperty float blue\n"
            "element face 1\nproperty list uchar int vertex_indices\nend_header\n")
    body = b"".join(struct.pack("<6f", p[0], p[1], p[2], nan if i == 3 else 0.5, 0.25, 1.0) for i, p in enumerate(T4))
    col["colors_nan_binary.ply"] = head.encode() + body + struct.pack("<B3i", 3, 0, 1, 2)
    for name, data in col.items():
        put("bad/" + name, data)
    # Bad everywhere (kind geom): a colour value outside its declared type, a truncated
    # binary file with colours.
    put("bad/ply_colour_type_range.ply", ply_colour_text(T4, [(0, 1, 2)], ("ushort", "ushort", "ushort"),
                                                         [(0, 0, 0), (1, 2, 3), (70000, 5, 6), (7, 8, 9)]))
    put("bad/ply_colour_truncated.ply", (head.encode() + body)[:-30])

    # ----------------------------------------------------------------------------------------
    # Degenerate geometry (well-formed files): the script's section C.
    octa = [(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4), (1, 0, 5), (2, 1, 5), (3, 2, 5), (0, 3, 5)]
    deg = {
        "coplanar.xyz": "".join("%d %d 0\n" % (i % 3, i // 3) for i in range(9)),
        "collinear.xyz": "".join("%d 0 0\n" % i for i in range(6)),
        "identical.xyz": "0.5 0.5 0.5\n" * 6,
        "three.xyz": "0 0 0\n1 0 0\n0 1 0\n",
        "one_point.xyz": "0.2 0.1 0.9\n" * 50,
        # A model whose vertices are all at one place, and one of zero area (an octahedron
        # flattened onto a line; every triangle collinear).
        "point_model.obj": obj_text([(0.25, 0.5, 0.75)] * 6, octa),
        "zero_area_model.obj": obj_text([(1, 0, 0), (-1, 0, 0), (0.5, 0, 0), (-0.5, 0, 0), (0.2, 0, 0),
                                         (-0.2, 0, 0)], octa),
        # A flat model (an octahedron in the plane z = 0): area but no volume.
        "flat_model.obj": obj_text([(1, 0, 0), (0, 1, 0), (-1, 0, 0), (0, -1, 0), (0.1, 0.1, 0), (-0.1, 0.2, 0)],
                                   octa),
        # Control meshes: one facet with a repeated vertex, one collinear facet, all facets
        # degenerate; and a small one the model is outside of (without the corners).
        "control_repeated.obj": obj_text(CV, CF[:-1] + [(CF[-1][0], CF[-1][0], CF[-1][1])]),
        "control_collinear.obj": obj_text(CV + [tuple((CV[0][k] + CV[1][k]) / 2 for k in range(3))],
                                          CF + [(0, 12, 1)]),
        "control_all_degenerate.obj": obj_text([(0, 0, 0), (1, 0, 0), (2, 0, 0), (3, 0, 0)], [(0, 1, 2), (1, 2, 3),
                                                                                              (0, 0, 3)]),
        "control_small.obj": obj_text([tuple(0.3 * c for c in p) for p in CV], CF),
        # Landmark targets all at one point; picks all at one pixel; a camera behind the model.
        "lm3_same_target.txt": "0 1 1 1\n3 1 1 1\n8 1 1 1\n17 1 1 1\n",
        "obs2d_same_pixel.txt": "".join("%d 0 320 240\n" % k for k in (0, 5, 9, 13, 21, 33)),
        "cams_behind.txt": "500 0 320 3200 0 500 240 2400 0 0 1 -10\n",
    }
    for name, data in deg.items():
        put("degenerate/" + name, data)

    # ----------------------------------------------------------------------------------------
    # Bindings, from one frozen by the dffd given.
    good_bind = os.path.join(HERE, "good/model.bind")
    tmp = good_bind + ".new"
    subprocess.run([dffd, "freeze", os.path.join(HERE, "good/model.obj"), os.path.join(HERE, "good/control.obj"),
                    "-o", tmp], check=True)
    g = open(tmp, "rb").read()
    os.remove(tmp)
    put("good/model.bind", g)
    n, m, mesh_m, e, t = struct.unpack_from("<5I", g, 16)
    assert g[:8] == b"DFFDBIND" and n == 42 and m == 20 and mesh_m == 12 and t == 80

    def with_u32(data, off, v):
        return data[:off] + struct.pack("<I", v) + data[off + 4:]

    col0 = 48 + 4 * (n + 1)                     # 16-bit column indices (N, M < 65536)
    weight0 = (col0 + 2 * e + 7) // 8 * 8
    # 3 control points and no corners, the stream cut to match: counts no binding can have.
    ctl0 = weight0 + 8 * e + 24 * n
    few = g[:ctl0 + 24 * 3] + g[ctl0 + 24 * m:]
    few = with_u32(with_u32(with_u32(few, 12, struct.unpack_from("<I", g, 12)[0] & ~1), 20, 3), 24, 3)
    few_controls = rechecksum(few[:40] + struct.pack("<d", 0.0) + few[48:])
    bb = {
        "bind_empty.bind": b"",
        "bind_text.bind": b"this is not a binding\n",
        "bind_truncated_header.bind": g[:40],
        "bind_truncated.bind": g[:len(g) // 2],
        "bind_magic.bind": rechecksum(b"DFFDBINX" + g[8:]),
        "bind_version.bind": rechecksum(with_u32(g, 8, 7)),
        "bind_counts.bind": rechecksum(with_u32(g, 16, n + 1)),
        "bind_huge_counts.bind": rechecksum(with_u32(with_u32(g, 16, 0x80000000), 28, 0x80000000)),
        "bind_few_controls.bind": few_controls,
        "bind_rows.bind": rechecksum(with_u32(g, 48 + 4 * 5, 0xFFFF)),
        "bind_column.bind": rechecksum(g[:col0] + struct.pack("<H", 999) + g[col0 + 2:]),
        "bind_weight_nan.bind": rechecksum(g[:weight0] + struct.pack("<d", float("nan")) + g[weight0 + 8:]),
        "bind_checksum.bind": g[:len(g) // 2] + bytes([g[len(g) // 2] ^ 0x10]) + g[len(g) // 2 + 1:],
        "bind_extended.bind": g + b"\0" * 8,
    }
    for name, data in bb.items():
        put("bad/" + name, data)

    print("make_corpus: %d files written" % len(written) if written else "make_corpus: corpus up to date")


if __name__ == "__main__":
    main()
