#!/usr/bin/python3
"""Independent clash counter for declash's end-to-end tests (does not use declash).

Reads the first model of a PDB/mmCIF file (plain or .gz) with gemmi, keeps the first
alternate location of each residue (as declash does), and with a scipy cKDTree counts the
unordered pairs of atoms of different residues closer than --tolerance (strictly less),
plus the minimum distance between atoms of different residues within max(tolerance, 3) Å
(null if there is none). Prints one JSON object: {"atoms", "residues", "clash_pairs",
"min_distance"}. Exit 0 on success (clashes or not), 2 on any error (also: no atoms).
"""
import argparse
import json
import math
import sys


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", help="PDB or mmCIF file (.gz ok)")
    parser.add_argument("--tolerance", type=float, default=2.0,
                        help="clash distance in Å (default 2.0)")
    args = parser.parse_args()
    if not (args.tolerance > 0 and math.isfinite(args.tolerance)):
        raise ValueError("--tolerance must be a positive number")

    import gemmi
    import numpy as np
    from scipy.spatial import cKDTree

    st = gemmi.read_structure(args.file)
    if len(st) == 0:
        raise ValueError(f"{args.file}: no models")
    model = st[0]
    # Keep atoms without an alternate location and those of each residue's first one.
    # (gemmi's remove_alternative_conformations() would also drop atoms that only share a name.)
    for chain in model:
        for residue in chain:
            altlocs = [a.altloc for a in residue if a.altloc != '\0']
            if altlocs:
                first = altlocs[0]
                for i in reversed(range(len(residue))):
                    if residue[i].altloc not in ('\0', first):
                        del residue[i]

    # One integer per residue, assigned while walking chains and residues, so that two
    # residues that happen to share (chain, seqid, name) in different places stay distinct.
    coords, residue_of_atom = [], []
    n_residues = 0
    for chain in model:
        for residue in chain:
            for atom in residue:
                coords.append((atom.pos.x, atom.pos.y, atom.pos.z))
                residue_of_atom.append(n_residues)
            n_residues += 1
    xyz = np.asarray(coords, dtype=np.float64).reshape(-1, 3)
    res = np.asarray(residue_of_atom, dtype=np.int64)
    if len(xyz) == 0:
        raise ValueError(f"{args.file}: no atoms")
    if not np.all(np.isfinite(xyz)):
        raise ValueError(f"{args.file}: non-finite coordinates")

    clash_pairs, min_distance = 0, None
    if len(xyz) > 1:
        search = max(args.tolerance, 3.0)
        pairs = cKDTree(xyz).query_pairs(search, output_type="ndarray")
        if len(pairs):
            pairs = pairs[res[pairs[:, 0]] != res[pairs[:, 1]]]
        if len(pairs):
            d = np.linalg.norm(xyz[pairs[:, 0]] - xyz[pairs[:, 1]], axis=1)
            d = d[d <= search]
            clash_pairs = int(np.count_nonzero(d < args.tolerance))
            if len(d):
                min_distance = float(d.min())

    print(json.dumps({"atoms": int(len(xyz)), "residues": n_residues,
                      "clash_pairs": clash_pairs, "min_distance": min_distance}))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())  # argparse's own usage errors exit 2 as well
    except Exception as e:  # noqa: BLE001 - any failure is an error exit
        print(f"independent_check: error: {e}", file=sys.stderr)
        sys.exit(2)
