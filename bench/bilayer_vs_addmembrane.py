#!/usr/bin/python3
"""declash bilayer side by side with OpenMM's Modeller.addMembrane (Debian's python3-simtk 7.7) on
the same protein and box: wall time, clashes left (pairs of atoms of different molecules closer
than 1.8 and 2.0 Å at the minimum image, molecules = connected components of OpenMM's bond graph),
area per lipid (box area / lipids per leaflet, protein included), water atoms within 10 Å of the
mid-plane. addMembrane runs with amber14-all + amber14/tip3p (its CHARMM36 path fails in OpenMM
7.7: "CustomNonbondedForce must have exactly as many particles as the System it belongs to").
Never run by the tests. Usage: bilayer_vs_addmembrane.py PATH/TO/declash PROTEIN.pdb OUTDIR
"""
import json
import os
import subprocess
import sys
import time

import numpy as np
from openmm import app, unit
from scipy.spatial import cKDTree


def measure(path):
    pdb = app.PDBFile(path)
    top = pdb.topology
    xyz = np.array(pdb.positions.value_in_unit(unit.angstrom))
    box = np.array([v.value_in_unit(unit.angstrom) for v in top.getUnitCellDimensions()])
    n = top.getNumAtoms()
    parent = list(range(n))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i
    for b in top.bonds():
        parent[find(b[0].index)] = find(b[1].index)
    for res in top.residues():  # waters and single atoms: one molecule per residue
        atoms = [a.index for a in res.atoms()]
        for a in atoms[1:]:
            parent[find(a)] = find(atoms[0])
    mol = np.array([find(i) for i in range(n)])
    w = np.mod(xyz, box)
    w[w >= box] = 0
    tree = cKDTree(w, boxsize=box)
    out = {"atoms": n, "box": box.tolist()}
    for t in (1.8, 2.0):
        pairs = tree.query_pairs(t, output_type="ndarray")
        pairs = pairs[mol[pairs[:, 0]] != mol[pairs[:, 1]]]
        out[f"clash_pairs_{t}"] = int(len(pairs))
    pz = [xyz[a.index, 2] for a in top.atoms() if a.name == "P"]
    mid = float(np.mean(pz))
    up = sum(1 for z in pz if z >= mid)
    out["lipids"] = [up, len(pz) - up]
    out["area_per_lipid"] = [box[0] * box[1] / max(1, up), box[0] * box[1] / max(1, len(pz) - up)]
    water = [a.index for a in top.atoms() if a.residue.name in ("HOH", "WAT")]
    d = xyz[water, 2] - mid
    d -= box[2] * np.round(d / box[2])
    out["water_atoms_in_core"] = int(np.count_nonzero(np.abs(d) < 10))
    return out


def main():
    declash, protein, outdir = sys.argv[1:4]
    os.makedirs(outdir, exist_ok=True)
    pdb = app.PDBFile(protein)
    ff = app.ForceField("amber14-all.xml", "amber14/tip3p.xml")
    m = app.Modeller(pdb.topology, pdb.positions)
    ext = np.ptp(np.array(pdb.positions.value_in_unit(unit.nanometer)), axis=0)
    pad = (10.0 - max(ext[0], ext[1])) / 2  # nm: a 100 x 100 Å membrane around the protein
    t = time.time()
    m.addMembrane(ff, lipidType="POPC", minimumPadding=pad * unit.nanometer, ionicStrength=0.15 * unit.molar)
    openmm_seconds = time.time() - t
    am = os.path.join(outdir, "addmembrane.pdb")
    app.PDBFile.writeFile(m.topology, m.positions, open(am, "w"))
    box = [v.value_in_unit(unit.angstrom) for v in m.topology.getUnitCellDimensions()]
    # declash on the same box (the patch's own 66.56 Å^2 per lipid, as addMembrane tiles it)
    # and the same protein; water to the same box height.
    water = (box[2] - 36.6) / 2
    dc = os.path.join(outdir, "declash.pdb")
    t = time.time()
    subprocess.run([declash, "bilayer", "--size", f"{box[0]:.4f}x{box[1]:.4f}", "--apl", "66.5617",
                    "--protein", protein, "--water", f"{water:.2f}", "-o", dc, "--overwrite", "-q"], check=True)
    declash_seconds = time.time() - t
    result = {"addMembrane": dict(seconds=openmm_seconds, **measure(am)),
              "declash": dict(seconds=declash_seconds, **measure(dc))}
    result["speedup"] = openmm_seconds / declash_seconds
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
