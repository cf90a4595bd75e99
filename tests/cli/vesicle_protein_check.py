#!/usr/bin/python3
"""Independent checks of `declash vesicle --protein` (tests/cli/mixed_cases.sh, vesicle_protein*).

Usage: vesicle_protein_check.py OUT.cif REPORT.json PROTEIN.pdb PLAIN.cif LIPIDS_ONLY.cif [START.cif]

Reads the written model with gemmi (no declash code): each protein copy is a chain whose first
residue is not a lipid, water or ion. For every copy it superposes the input file's atoms on the
written ones (Kabsch, numpy) and checks: the copy is the file moved rigidly (RMSD < 0.01 Å); the
file's point (centroid x, centroid y, z = 0) lies within 3 Å of the report's mid-plane radius from
the vesicle's centre (the origin); the file's z axis is within 3 degrees of the radial direction
there; no lipid centroid of the copy's side is within 8 Å of its axis, where PLAIN.cif (the same
vesicle without proteins) has some. With START.cif (the same run stopped after its first
iteration, before any pose trial: lipids moved at most a step) that footprint is checked there,
on the lipids as built: the solve may then let a lipid settle nearer the axis where the protein
is narrower than its footprint (BPTI is not a membrane protein), and the caller's clash checks
cover the final model. The copies are more than 90 degrees apart on the sphere; the
lipids in the file are the report's planned lipids less the report's displaced ones, every copy
displaced some, and the report's copies and atoms are those in the file. Writes LIPIDS_ONLY.cif:
the model without the proteins (their own residues touch each other, so the caller counts
clashes among the rest with residue bodies, and between the proteins' chains and the rest with
chain bodies). Prints one line per copy.
"""
import json
import sys

import gemmi
import numpy as np

NOT_PROTEIN = ("POP", "HOH", "SOD", "CLA")


def chains(path):
    return list(gemmi.read_structure(path)[0])


def lipids_and_copies(model):
    """The lipids' centroids and each protein copy's atoms."""
    copies, lipids = [], []
    for ch in model:
        if ch[0].name == "POP":
            lipids += [np.mean([[a.pos.x, a.pos.y, a.pos.z] for a in res], axis=0) for res in ch if res.name == "POP"]
        elif ch[0].name not in NOT_PROTEIN:
            copies.append(np.array([[a.pos.x, a.pos.y, a.pos.z] for res in ch for a in res]))
    return np.array(lipids), copies


def file_rotation(ref_xyz, xyz):
    """Kabsch: the rotation that takes the file's atoms onto a copy's (world = rot @ file + t)."""
    p, q = ref_xyz - ref_xyz.mean(axis=0), xyz - xyz.mean(axis=0)
    u, _, vt = np.linalg.svd(p.T @ q)
    d = np.sign(np.linalg.det(vt.T @ u.T))
    return vt.T @ np.diag([1.0, 1.0, d]) @ u.T


def near_axis(points, axis):
    """Points on the axis's positive side within 8 Å of it."""
    along = points @ axis
    off = np.linalg.norm(points - np.outer(along, axis), axis=1)
    return int(((off < 8) & (along > 0)).sum())


def main():
    cif, report_path, protein_pdb, plain_cif, lipids_only = sys.argv[1:6]
    start_cif = sys.argv[6] if len(sys.argv) > 6 else None
    report = json.load(open(report_path))
    model = chains(cif)
    ref = gemmi.read_structure(protein_pdb)
    ref_xyz = np.array([[a.pos.x, a.pos.y, a.pos.z] for ch in ref[0] for r in ch for a in r])
    radius = report["vesicle"]["radius"]
    (protein,) = report["proteins"]
    lipids, copies = lipids_and_copies(model)
    start_lipids, start_copies = lipids_and_copies(chains(start_cif)) if start_cif else (lipids, copies)
    assert len(start_copies) == len(copies), (len(start_copies), len(copies))
    plain, _ = lipids_and_copies(chains(plain_cif))
    assert len(copies) == protein["copies"] == 2, (len(copies), protein["copies"])
    assert all(len(c) == len(ref_xyz) == protein["atoms"] for c in copies), [len(c) for c in copies]
    planned = report["vesicle"]["outer_lipids"] + report["vesicle"]["inner_lipids"]
    displaced = protein["lipids_displaced"]
    assert len(lipids) == planned - sum(displaced), (len(lipids), planned, displaced)
    assert len(plain) == planned, (len(plain), planned)
    assert all(d > 0 for d in displaced), displaced
    c_ref = ref_xyz.mean(axis=0)
    axes = []
    for k, xyz in enumerate(copies):
        p, q = ref_xyz - c_ref, xyz - xyz.mean(axis=0)
        rot = file_rotation(ref_xyz, xyz)
        rmsd = float(np.sqrt(((p @ rot.T - q) ** 2).sum(axis=1).mean()))
        t = xyz.mean(axis=0) - rot @ c_ref
        origin = rot @ np.array([c_ref[0], c_ref[1], 0.0]) + t
        distance = float(np.linalg.norm(origin))
        angle = float(np.degrees(np.arccos(np.clip(rot[:, 2] @ (origin / distance), -1, 1))))
        axis = rot[:, 2]
        start_axis = file_rotation(ref_xyz, start_copies[k])[:, 2] if start_cif else axis
        near = near_axis(start_lipids, start_axis)
        near_plain = near_axis(plain, axis)
        print(f"copy {k + 1}: rmsd {rmsd:.4f} Å; mid-plane point {distance:.2f} Å from the centre (radius {radius:.2f}); "
              f"z axis {angle:.2f} degrees from radial; lipid centroids within 8 Å of its axis{' at the start' if start_cif else ''}: {near} "
              f"(without proteins: {near_plain}); displaced {displaced[k]}")
        assert rmsd < 0.01, rmsd
        assert abs(distance - radius) < 3.0, (distance, radius)
        assert angle < 3.0, angle
        assert near == 0 and near_plain > 0, (near, near_plain)
        axes.append(axis)
    apart = float(np.degrees(np.arccos(np.clip(axes[0] @ axes[1], -1, 1))))
    print(f"copies {apart:.1f} degrees apart")
    assert apart > 90, apart
    # The file less the proteins' _atom_site rows (label_asym_id, the 7th column: a protein
    # chain is one subchain, its chain's name); as text, since gemmi's setup_entities is
    # quadratic in residues.
    proteins = {ch.name for ch in model if ch[0].name not in NOT_PROTEIN}
    left_out = 0
    with open(cif) as f, open(lipids_only, "w") as out:
        for line in f:
            if line.startswith("HETATM ") and line.split(None, 7)[6] in proteins:
                left_out += 1
            else:
                out.write(line)
    assert left_out == sum(len(c) for c in copies), (left_out, "protein atoms not found by their chain's subchain id")


if __name__ == "__main__":
    main()
