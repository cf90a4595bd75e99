#!/usr/bin/python3
"""Independent measures of a planar bilayer model (does not use declash): reads a PDB or mmCIF
file with gemmi, its orthorhombic cell (CRYST1 / _cell) as the periodic box, and prints one JSON
object:

  lipids_upper, lipids_lower   lipids (residues with a P atom) whose P lies above / below the
                               mid-plane (the mean z of all P atoms)
  area_per_lipid               [upper, lower]: cell a * b / lipids of that leaflet (Å^2)
  thickness_pp                 mean P z of the upper leaflet minus that of the lower (Å)
  cos_median, cos_min          [upper, lower]: the lipid axis (the mid-point of the two chain-end
                               carbons C2n and C3n, largest n, to P) against the leaflet normal
  waters, sodium, chloride     HOH/WAT/TIP3 residues, Na and Cl atoms
  water_atoms_in_core          water and ion atoms within 10 Å of the mid-plane (minimum image)
  water_density                [upper, lower]: water mass whose O lies in |z - mid| >= FROM (the
                               --water-from argument) over the slab's volume less that of the
                               lipid and protein atoms there (their mass / 1.35 g/cm^3)
  bulk_density                 [upper, lower]: water mass whose O lies beyond the bulk start of
                               that side (the 99.9th percentile of the lipid and protein atoms'
                               heights there) up to half the cell's height, over that volume
  bulk_slab_density            [upper, lower]: the same in whole 2 Å slabs from the bulk start
                               outward (the slab nearest the lipids first)
  protein_atoms                atoms of residues that are neither lipid, water nor ion
  lipid_atoms_near_protein     lipid atoms closer than --tolerance to a protein atom (periodic)
  solvent_atoms_near_protein   water and ion atoms closer than --tolerance to a protein atom
With --without-protein OUT, also writes the model without its protein atoms to OUT (PDB), for a
clash count between the remaining molecules.
Exit 0 on success, 2 on any error.
"""
import argparse
import json
import re
import sys

WATER = {"HOH", "WAT", "TIP3", "SOL", "TIP", "T3P"}
AVOGADRO = 6.02214076e23


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file")
    parser.add_argument("--water-from", type=float, default=None,
                        help="Å from the mid-plane where the water slabs start (for water_density)")
    parser.add_argument("--tolerance", type=float, default=1.8)
    parser.add_argument("--without-protein", default=None)
    args = parser.parse_args()

    import gemmi
    import numpy as np
    from scipy.spatial import cKDTree

    st = gemmi.read_structure(args.file)
    cell = st.cell
    if not (cell.a > 0 and cell.b > 0 and cell.c > 0):
        raise ValueError(f"{args.file}: no unit cell")
    box = np.array([cell.a, cell.b, cell.c])
    model = st[0]
    p_z, axes, lipid_xyz, solute_z, solute_mass, protein_xyz = [], [], [], [], [], []
    water_o, ion_z, solvent_xyz = [], [], []
    waters = sodium = chloride = 0
    tail = re.compile(r"^C([23])(\d+)$")
    for chain in model:
        for res in chain:
            names = {a.name: a for a in res}
            if res.name in WATER:
                waters += 1
                for a in res:
                    if a.element.name == "O":
                        water_o.append(a.pos.z)
                    ion_z.append(a.pos.z)
                    solvent_xyz.append((a.pos.x, a.pos.y, a.pos.z))
                continue
            if len(res) == 1 and res[0].element.name in ("Na", "Cl"):
                sodium += res[0].element.name == "Na"
                chloride += res[0].element.name == "Cl"
                ion_z.append(res[0].pos.z)
                solvent_xyz.append((res[0].pos.x, res[0].pos.y, res[0].pos.z))
                continue
            if "P" in names and len(res) > 20:
                p = names["P"].pos
                ends = {}
                for a in res:
                    m = tail.match(a.name)
                    if m and int(m.group(2)) > ends.get(m.group(1), (-1, None))[0]:
                        ends[m.group(1)] = (int(m.group(2)), a.pos)
                p_z.append(p.z)
                if len(ends) == 2:
                    mid = (ends["2"][1] + ends["3"][1]) * 0.5
                    v = np.array([p.x - mid.x, p.y - mid.y, p.z - mid.z])
                    axes.append(v / np.linalg.norm(v))
                else:
                    axes.append(None)
                for a in res:
                    lipid_xyz.append((a.pos.x, a.pos.y, a.pos.z))
                    solute_z.append(a.pos.z)
                    solute_mass.append(a.element.weight)
                continue
            for a in res:
                protein_xyz.append((a.pos.x, a.pos.y, a.pos.z))
                solute_z.append(a.pos.z)
                solute_mass.append(a.element.weight)
    if not p_z:
        raise ValueError(f"{args.file}: no lipids (residues with a P atom)")
    p_z = np.array(p_z)
    mid = p_z.mean()
    upper = p_z >= mid
    out = {"lipids_upper": int(upper.sum()), "lipids_lower": int((~upper).sum())}
    area = cell.a * cell.b
    out["area_per_lipid"] = [area / max(1, out["lipids_upper"]), area / max(1, out["lipids_lower"])]
    out["thickness_pp"] = float(p_z[upper].mean() - p_z[~upper].mean())
    cosines = [[], []]
    for i, ax in enumerate(axes):
        if ax is not None:
            cosines[0 if upper[i] else 1].append(ax[2] if upper[i] else -ax[2])
    out["cos_median"] = [float(np.median(c)) if c else None for c in cosines]
    out["cos_min"] = [float(np.min(c)) if c else None for c in cosines]
    out["waters"], out["sodium"], out["chloride"] = waters, sodium, chloride

    def dz(z):  # minimum-image height above the mid-plane
        d = np.asarray(z) - mid
        return d - box[2] * np.round(d / box[2])

    out["water_atoms_in_core"] = int(np.count_nonzero(np.abs(dz(ion_z)) < 10.0)) if ion_z else 0
    if args.water_from is not None and water_o:
        h, sz = dz(water_o), dz(solute_z)
        vol = np.asarray(solute_mass) / 1.35 * 1e24 / AVOGADRO
        dens = []
        half = box[2] / 2
        for sign in (1, -1):
            w = np.count_nonzero((sign * h >= args.water_from) & (sign * h < half))
            solute = vol[(sign * sz >= args.water_from) & (sign * sz < half)].sum()
            free = area * (half - args.water_from) - solute
            dens.append(float(w * 18.015 * 1e24 / AVOGADRO / free))
        out["water_density"] = dens
    if water_o:
        h, sz = dz(water_o), dz(solute_z)
        half = box[2] / 2
        mass = 18.015 * 1e24 / AVOGADRO  # g per water, times 1e24 (so over Å^3: g/cm^3)
        bulk, slabs = [], []
        for sign in (1, -1):
            side = sign * sz[sign * sz > 0]
            start = float(np.percentile(side, 99.9)) if side.size else 0.0
            w = sign * h
            bulk.append(float(np.count_nonzero((w >= start) & (w < half)) * mass / (area * (half - start)))
                        if half > start else None)
            edges = np.arange(start, half - 2.0 + 1e-9, 2.0)
            slabs.append([float(np.count_nonzero((w >= e) & (w < e + 2.0)) * mass / (area * 2.0)) for e in edges])
        out["bulk_density"] = bulk
        out["bulk_slab_density"] = slabs
    out["protein_atoms"] = len(protein_xyz)
    near = 0
    if protein_xyz:
        lx = np.mod(np.array(lipid_xyz), box)
        px = np.mod(np.array(protein_xyz), box)
        lx[lx >= box] = 0
        px[px >= box] = 0
        tree = cKDTree(px, boxsize=box)
        near = int(np.count_nonzero(tree.query(lx, distance_upper_bound=args.tolerance)[0] < args.tolerance))
    out["lipid_atoms_near_protein"] = near
    near = 0
    if protein_xyz and solvent_xyz:
        sx = np.mod(np.array(solvent_xyz), box)
        sx[sx >= box] = 0
        near = int(np.count_nonzero(tree.query(sx, distance_upper_bound=args.tolerance)[0] < args.tolerance))
    out["solvent_atoms_near_protein"] = near
    if args.without_protein:
        for chain in model:
            for i in reversed(range(len(chain))):
                res = chain[i]
                is_lipid = any(a.name == "P" for a in res) and len(res) > 20
                is_solvent = res.name in WATER or (len(res) == 1 and res[0].element.name in ("Na", "Cl"))
                if not is_lipid and not is_solvent:
                    del chain[i]
        st.remove_empty_chains()
        st.write_pdb(args.without_protein)
    print(json.dumps(out))


if __name__ == "__main__":
    try:
        main()
    except Exception as e:  # any problem: a clear message and exit 2
        print(f"bilayer_check: {e}", file=sys.stderr)
        sys.exit(2)
