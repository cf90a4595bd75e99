#!/usr/bin/python3
"""Independent clash counter for declash's end-to-end tests (does not use declash).

Reads the first model of a PDB/mmCIF file (plain or .gz) with gemmi, keeps the first
alternate location of each residue (as declash does), and with a scipy cKDTree counts the
unordered pairs of atoms of different bodies (--rigid residue: residues; chain: chains by
name) that clash: with --radii uniform closer than --tolerance (default 2.0 Å), with --radii
vdw closer than r1 + r2 - tolerance (default 0.4 Å), r = gemmi's van der Waals radius of the
element times --radius-scale (strictly less in both cases). Also the minimum distance between
atoms of different bodies within max(largest clash distance, 3) Å (null if there is none).
Also the clashscore as `declash check` defines it, counted separately: 1000 * (pairs of atoms of
different bodies whose van der Waals overlap r1 + r2 - d is at least 0.4 Å, gemmi's radii
unscaled) / atoms. With --periodic, every distance is taken at its minimum image in the file's
unit cell (PDB CRYST1, mmCIF _cell), orthorhombic or not (a non-orthogonal cell: every point
wrapped into the cell, then pairs with each of the 27 shifted copies, the shortest kept). Prints one JSON object: {"atoms", "residues", "bodies", "clash_pairs",
"min_distance", "max_overlap", "near_limit_pairs" (pairs within 1e-4 Å of their clash distance,
which a float implementation may count either way), "serious_overlaps", "clashscore"}. Exit 0 on
success (clashes or not), 2 on any error (also: no atoms).
"""
import argparse
import json
import math
import sys


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", help="PDB or mmCIF file (.gz ok)")
    parser.add_argument("--tolerance", type=float, default=None,
                        help="uniform: clash distance in Å (default 2.0); vdw: allowed overlap "
                             "in Å (default 0.4)")
    parser.add_argument("--radii", choices=("uniform", "vdw"), default="uniform")
    parser.add_argument("--radius-scale", type=float, default=1.0)
    parser.add_argument("--rigid", choices=("residue", "chain"), default="residue")
    parser.add_argument("--periodic", action="store_true",
                        help="minimum-image distances in the file's unit cell (any angles)")
    args = parser.parse_args()
    vdw = args.radii == "vdw"
    if args.tolerance is None:
        args.tolerance = 0.4 if vdw else 2.0
    if not math.isfinite(args.tolerance) or args.tolerance < 0 or (not vdw and args.tolerance == 0):
        raise ValueError("--tolerance must be a positive number")
    if not (args.radius_scale > 0 and math.isfinite(args.radius_scale)):
        raise ValueError("--radius-scale must be a positive number")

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
    # With --rigid chain, one integer per chain name instead.
    coords, body_of_atom, radius_of_atom = [], [], []
    n_residues = 0
    chain_ids = {}
    for chain in model:
        for residue in chain:
            if args.rigid == "chain":
                body = chain_ids.setdefault(chain.name, len(chain_ids))
            else:
                body = n_residues
            for atom in residue:
                coords.append((atom.pos.x, atom.pos.y, atom.pos.z))
                body_of_atom.append(body)
                radius_of_atom.append(atom.element.vdw_r * args.radius_scale)
            n_residues += 1
    xyz = np.asarray(coords, dtype=np.float64).reshape(-1, 3)
    res = np.asarray(body_of_atom, dtype=np.int64)
    rad = np.asarray(radius_of_atom, dtype=np.float64)
    if len(xyz) == 0:
        raise ValueError(f"{args.file}: no atoms")
    if not np.all(np.isfinite(xyz)):
        raise ValueError(f"{args.file}: non-finite coordinates")
    box = None
    if args.periodic:
        cell = st.cell
        if not (cell.a > 0 and cell.b > 0 and cell.c > 0):
            raise ValueError(f"{args.file}: --periodic, but the file has no unit cell")
        if any(abs(angle - 90.0) > 1e-3 for angle in (cell.alpha, cell.beta, cell.gamma)):
            # Rows a, b, c of the cell (gemmi's orthogonalisation matrix holds them as columns).
            lattice = np.array(cell.orth.mat.tolist()).T
            frac = np.linalg.solve(lattice.T, xyz.T).T
            xyz = (frac - np.floor(frac)) @ lattice
        else:
            box = np.array([cell.a, cell.b, cell.c])
            xyz = np.mod(xyz, box)
            xyz[xyz >= box] = 0.0  # np.mod can round up to the edge itself
    lattice = locals().get("lattice")

    def cell_pairs(search):
        """Pairs (i < j) within `search` at their shortest image among the 27 shifted copies."""
        base = cKDTree(xyz)
        best = {}
        r = (-1, 0, 1)
        for n in [(a, b, c) for a in r for b in r for c in r]:
            shift = np.array(n, dtype=float) @ lattice
            m = base.sparse_distance_matrix(cKDTree(xyz + shift), search, output_type="ndarray")
            for i, j, d in zip(m["i"], m["j"], m["v"]):
                if i == j:
                    continue
                key = (min(i, j), max(i, j))
                if d < best.get(key, np.inf):
                    best[key] = d
        if not best:
            return np.zeros((0, 2), dtype=np.int64), np.zeros(0)
        keys = np.array(list(best.keys()), dtype=np.int64)
        return keys, np.array(list(best.values()))

    def tree():
        return cKDTree(xyz, boxsize=box) if box is not None else cKDTree(xyz)

    def distances(pairs):
        d = xyz[pairs[:, 0]] - xyz[pairs[:, 1]]
        if box is not None:
            d -= box * np.round(d / box)
        return np.linalg.norm(d, axis=1)

    clash_pairs, min_distance, max_overlap, near_limit = 0, None, None, 0
    if len(xyz) > 1:
        largest = 2 * rad.max() - args.tolerance if vdw else args.tolerance
        search = max(largest, 3.0)
        if lattice is not None:
            pairs, d_all = cell_pairs(search)
        else:
            pairs = tree().query_pairs(search, output_type="ndarray")
            d_all = None
        if len(pairs):
            other = res[pairs[:, 0]] != res[pairs[:, 1]]
            pairs = pairs[other]
            d_all = d_all[other] if d_all is not None else None
        if len(pairs):
            d = distances(pairs) if d_all is None else d_all
            keep = d <= search
            d, pairs = d[keep], pairs[keep]
            if vdw:
                limit = rad[pairs[:, 0]] + rad[pairs[:, 1]] - args.tolerance
            else:
                limit = np.full(len(d), args.tolerance)
            clashing = d < limit
            clash_pairs = int(np.count_nonzero(clashing))
            # Pairs this close to their limit may fall either way in float arithmetic.
            near_limit = int(np.count_nonzero(np.abs(d - limit) < 1e-4))
            if clash_pairs:
                max_overlap = float((limit - d)[clashing].max())
            if len(d):
                min_distance = float(d.min())

    # Clashscore: its own search, unscaled radii, overlap >= 0.4 Å (inclusive).
    serious = 0
    if len(xyz) > 1:
        bondi = np.asarray([r / args.radius_scale for r in radius_of_atom])
        if lattice is not None:
            pairs, d_all = cell_pairs(2 * bondi.max() - 0.4)
        else:
            pairs = tree().query_pairs(2 * bondi.max() - 0.4, output_type="ndarray")
            d_all = None
        if len(pairs):
            other = res[pairs[:, 0]] != res[pairs[:, 1]]
            pairs = pairs[other]
            d = distances(pairs) if d_all is None else d_all[other]
            serious = int(np.count_nonzero(bondi[pairs[:, 0]] + bondi[pairs[:, 1]] - d >= 0.4))

    print(json.dumps({"atoms": int(len(xyz)), "residues": n_residues,
                      "bodies": int(len(np.unique(res))), "clash_pairs": clash_pairs,
                      "min_distance": min_distance, "max_overlap": max_overlap,
                      "near_limit_pairs": near_limit,
                      "serious_overlaps": serious,
                      "clashscore": 1000.0 * serious / len(xyz)}))
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())  # argparse's own usage errors exit 2 as well
    except Exception as e:  # noqa: BLE001 - any failure is an error exit
        print(f"independent_check: error: {e}", file=sys.stderr)
        sys.exit(2)
