#!/usr/bin/python3
"""Writes COPIES copies of the first chain of a PDB/mmCIF file, each a new chain (A, B, ...),
centred on the points of a cubic lattice with spacing SPACING Å and turned by a random rotation
(seeded), as PDB or mmCIF by the output's extension. With a spacing below the molecule's
diameter the copies interpenetrate: a crowded assembly for `declash resolve` tests. Uses
python3-gemmi and numpy only (independent of declash).

usage: make_crowded_copies.py IN OUT --copies 8 --spacing 22 --seed 1 [--cell] [--no-hydrogens]
"""
import argparse
import math

import gemmi
import numpy as np


def random_rotation(rng):
    # Uniform random unit quaternion (Shoemake).
    u1, u2, u3 = rng.random(3)
    a, b = math.sqrt(1 - u1), math.sqrt(u1)
    w, x, y, z = (b * math.cos(2 * math.pi * u3), a * math.sin(2 * math.pi * u2),
                  a * math.cos(2 * math.pi * u2), b * math.sin(2 * math.pi * u3))
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def main():
    p = argparse.ArgumentParser()
    p.add_argument("input")
    p.add_argument("output")
    p.add_argument("--copies", type=int, default=8)
    p.add_argument("--spacing", type=float, default=22.0)
    p.add_argument("--seed", type=int, default=1)
    p.add_argument("--cell", action="store_true", help="give the output a unit cell (CRYST1)")
    p.add_argument("--no-hydrogens", action="store_true", help="leave out the hydrogen atoms")
    args = p.parse_args()
    rng = np.random.default_rng(args.seed)
    src = gemmi.read_structure(args.input)
    if args.no_hydrogens:
        src.remove_hydrogens()
    chain = src[0][0]
    xyz = np.array([[a.pos.x, a.pos.y, a.pos.z] for r in chain for a in r])
    centre = xyz.mean(axis=0)
    side = math.ceil(args.copies ** (1 / 3) - 1e-9)
    st = gemmi.Structure()
    st.name = "crowded"
    model = gemmi.Model("1")
    names = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789"
    for k in range(args.copies):
        cell = np.array([k % side, (k // side) % side, k // (side * side)], dtype=float)
        shift = cell * args.spacing
        rot = random_rotation(rng)
        new = gemmi.Chain(names[k])
        for r in chain:
            res = r.clone()
            for a in res:
                v = rot @ (np.array([a.pos.x, a.pos.y, a.pos.z]) - centre) + shift
                a.pos = gemmi.Position(*v)
            new.add_residue(res)
        model.add_chain(new)
    st.add_model(model)
    if args.cell:
        st.cell = gemmi.UnitCell(side * args.spacing, side * args.spacing, side * args.spacing, 90, 90, 90)
        st.spacegroup_hm = "P 1"
    st.setup_entities()
    if args.output.endswith(".pdb"):
        st.write_pdb(args.output)
    else:
        st.make_mmcif_document().write_file(args.output)


if __name__ == "__main__":
    main()
