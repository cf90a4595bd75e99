#!/usr/bin/python3
"""Converts the PDB structure files of a Packmol input to mmCIF or xyz with gemmi, for the tests
that run the same packing from each format (tests/cli/pack_test.sh formats).

Usage: convert_structures.py INPUT.inp BASE OUTDIR [--gzip]
  Reads INPUT.inp, converts each structure file it names (relative to BASE) into OUTDIR as mmCIF
  (.cif, or .cif.gz with --gzip) and as xyz, and writes OUTDIR/cif.inp and OUTDIR/xyz.inp: the
  input with its structure paths replaced by those files.
mmCIF: gemmi's make_mmcif_document of gemmi's reading of the PDB, plus a _struct_conn row of type
covale for each bond of its CONECT records (read here, by their fixed columns), partners by
chain, residue and atom name. xyz: the element (gemmi's) and the coordinates as the PDB has them.
"""
import gzip
import os
import sys

import gemmi


def conect_bonds(path):
    """Atom-serial pairs (a < b) of the CONECT records, in order."""
    bonds, seen = [], set()
    for line in open(path):
        if not line.startswith("CONECT"):
            continue
        line = line.rstrip("\n").ljust(31)
        a = int(line[6:11])
        for c in range(11, 31, 5):
            f = line[c:c + 5].strip()
            if f:
                pair = tuple(sorted((a, int(f))))
                if pair not in seen and pair[0] != pair[1]:
                    seen.add(pair)
                    bonds.append(pair)
    return bonds


def to_mmcif(pdb, out, zipped):
    st = gemmi.read_structure(pdb)
    st.setup_entities()
    serial = {}  # PDB serial -> (chain, residue, atom)
    for ch in st[0]:
        for res in ch:
            for at in res:
                serial[at.serial] = (ch, res, at)
    for k, (a, b) in enumerate(conect_bonds(pdb)):
        c = gemmi.Connection()
        c.name = f"covale{k + 1}"
        c.type = gemmi.ConnectionType.Covale
        for partner, s in ((c.partner1, a), (c.partner2, b)):
            ch, res, at = serial[s]
            partner.chain_name = ch.name
            partner.res_id = gemmi.ResidueId()
            partner.res_id.name = res.name
            partner.res_id.seqid = res.seqid
            partner.atom_name = at.name
        st.connections.append(c)
    text = st.make_mmcif_document().as_string()
    (gzip.open if zipped else open)(out, "wt").write(text)


def to_xyz(pdb, out):
    st = gemmi.read_structure(pdb)
    atoms = [at for ch in st[0] for res in ch for at in res]
    with open(out, "w") as f:
        f.write(f"{len(atoms)}\nconverted from {os.path.basename(pdb)}\n")
        for at in atoms:
            f.write(f"{at.element.name} {at.pos.x:.3f} {at.pos.y:.3f} {at.pos.z:.3f}\n")


def main():
    inp, base, outdir = sys.argv[1:4]
    zipped = "--gzip" in sys.argv[4:]
    inputs = {"cif": [], "xyz": []}
    for line in open(inp):
        words = line.split()
        converted = {fmt: line for fmt in inputs}
        if words and words[0].lower() == "structure":
            src = os.path.join(base, words[1])
            stem = os.path.splitext(os.path.basename(words[1]))[0]
            cif = os.path.join(outdir, stem + (".cif.gz" if zipped else ".cif"))
            xyz = os.path.join(outdir, stem + ".xyz")
            to_mmcif(src, cif, zipped)
            to_xyz(src, xyz)
            converted = {"cif": line.replace(words[1], cif, 1), "xyz": line.replace(words[1], xyz, 1)}
        for fmt in inputs:
            inputs[fmt].append(converted[fmt])
    for fmt, lines in inputs.items():
        with open(os.path.join(outdir, fmt + ".inp"), "w") as f:
            f.write("".join(lines))


if __name__ == "__main__":
    main()
