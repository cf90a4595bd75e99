#!/usr/bin/python3
"""Compares a `declash resolve` output with its input using python3-gemmi only: everything but
the coordinates must be equal (models, chains, residue names and numbers, atom names,
elements, alternate locations, occupancies, B factors, charges, unit cell and space group;
for mmCIF to mmCIF also every CIF category other than _atom_site and every _atom_site column
other than Cartn_x/y/z, value by value). Prints JSON {"atoms", "moved_atoms", "max_shift",
"moved_chains"} and exits 0; exits 1 naming the first difference.

usage: compare_structures.py IN OUT [--unchanged-chains A,B]  (those chains must not move)
"""
import argparse
import json
import math
import sys

import gemmi


def fail(message):
    print("compare_structures: " + message, file=sys.stderr)
    sys.exit(1)


def atoms_of(st):
    out = []
    for m in st:
        for ch in m:
            for r in ch:
                for a in r:
                    out.append((m.name, ch.name, r.name, str(r.seqid), a.name, a.element.name, a.altloc,
                                round(a.occ, 2), round(a.b_iso, 2), a.charge, (a.pos.x, a.pos.y, a.pos.z)))
    return out


def main():
    p = argparse.ArgumentParser()
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--unchanged-chains", default="")
    args = p.parse_args()
    a, b = gemmi.read_structure(args.input), gemmi.read_structure(args.output)
    if len(a) != len(b):
        fail(f"models: {len(a)} vs {len(b)}")
    ca, cb = a.cell, b.cell
    if [ca.a, ca.b, ca.c, ca.alpha, ca.beta, ca.gamma] != [cb.a, cb.b, cb.c, cb.alpha, cb.beta, cb.gamma]:
        fail(f"unit cell {ca} vs {cb}")
    if a.spacegroup_hm != b.spacegroup_hm:
        fail(f"space group {a.spacegroup_hm} vs {b.spacegroup_hm}")
    xa, xb = atoms_of(a), atoms_of(b)
    if len(xa) != len(xb):
        fail(f"atoms: {len(xa)} vs {len(xb)}")
    unchanged = set(filter(None, args.unchanged_chains.split(",")))
    moved, max_shift, moved_chains = 0, 0.0, set()
    for u, v in zip(xa, xb):
        if u[:-1] != v[:-1]:
            fail(f"atom record differs beyond coordinates: {u[:-1]} vs {v[:-1]}")
        d = math.dist(u[-1], v[-1])
        if d > 0:
            moved += 1
            moved_chains.add(u[1])
            max_shift = max(max_shift, d)
            if u[1] in unchanged:
                fail(f"atom {u[:6]} of unchanged chain {u[1]} moved by {d:.4f} Å")
    lower = args.input.lower().replace(".gz", "")
    if lower.endswith(".cif") and args.output.lower().replace(".gz", "").endswith(".cif"):
        da, db = gemmi.cif.read(args.input), gemmi.cif.read(args.output)
        for ba, bb in zip(da, db):
            if ba.name != bb.name:
                fail(f"block name {ba.name} vs {bb.name}")
            for cat in ba.get_mmcif_category_names():
                ta, tb = ba.get_mmcif_category(cat), bb.get_mmcif_category(cat)
                for key, values in ta.items():
                    if cat == "_atom_site." and key in ("Cartn_x", "Cartn_y", "Cartn_z"):
                        continue
                    if tb.get(key) != values:
                        fail(f"mmCIF {cat}{key} differs")
            if sorted(ba.get_mmcif_category_names()) != sorted(bb.get_mmcif_category_names()):
                fail("mmCIF categories differ")
    print(json.dumps({"atoms": len(xa), "moved_atoms": moved, "max_shift": max_shift,
                      "moved_chains": sorted(moved_chains)}))


if __name__ == "__main__":
    main()
