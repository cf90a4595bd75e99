#!/usr/bin/env python3
"""Pixel statistics of a PNG for the declash-view tests, decoded here with the standard library
only (zlib + the PNG filters), independently of the encoder the viewer uses.

Usage: png_stats.py FILE.png [BACKGROUND_HEX]
Prints JSON: width, height, distinct colours, red pixels (R >= 120, G and B <= 0.45 R: the
colliding colour, however it is shaded), green pixels (G >= 100, R and B <= 0.7 G: at rest), and
the fraction of pixels within 8 of the background colour."""
import json
import struct
import sys
import zlib


def decode(path):
    data = open(path, "rb").read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise SystemExit(f"{path}: not a PNG file")
    pos, idat, header = 8, b"", None
    while pos < len(data):
        length, kind = struct.unpack(">I4s", data[pos:pos + 8])
        body = data[pos + 8:pos + 8 + length]
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat += body
        elif kind == b"IEND":
            break
        pos += 12 + length
    width, height, depth, colour_type, _, _, interlace = header
    if depth != 8 or colour_type not in (2, 6) or interlace:
        raise SystemExit(f"{path}: only 8-bit RGB/RGBA non-interlaced PNGs are handled")
    bpp = 3 if colour_type == 2 else 4
    raw = zlib.decompress(idat)
    stride = width * bpp
    rows, prev, at = [], bytearray(stride), 0
    for _ in range(height):
        kind, line = raw[at], bytearray(raw[at + 1:at + 1 + stride])
        at += 1 + stride
        for i in range(stride):
            a = line[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            if kind == 1:
                line[i] = (line[i] + a) & 255
            elif kind == 2:
                line[i] = (line[i] + b) & 255
            elif kind == 3:
                line[i] = (line[i] + (a + b) // 2) & 255
            elif kind == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if pa <= pb and pa <= pc else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 255
            elif kind != 0:
                raise SystemExit(f"{path}: bad filter type {kind}")
        rows.append(bytes(line))
        prev = line
    return width, height, bpp, rows


def main():
    path = sys.argv[1]
    bg = bytes.fromhex(sys.argv[2]) if len(sys.argv) > 2 else None
    width, height, bpp, rows = decode(path)
    colours, red, green, background = set(), 0, 0, 0
    for row in rows:
        for i in range(0, len(row), bpp):
            r, g, b = row[i], row[i + 1], row[i + 2]
            colours.add((r, g, b))
            if r >= 120 and g <= 0.45 * r and b <= 0.45 * r:
                red += 1
            if g >= 100 and r <= 0.7 * g and b <= 0.7 * g:
                green += 1
            if bg and abs(r - bg[0]) <= 8 and abs(g - bg[1]) <= 8 and abs(b - bg[2]) <= 8:
                background += 1
    print(json.dumps({"width": width, "height": height, "colours": len(colours), "red": red,
                      "green": green, "background_fraction": background / (width * height)}))


main()
