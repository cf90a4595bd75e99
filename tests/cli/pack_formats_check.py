#!/usr/bin/python3
"""Compares declash pack's mmCIF output with its PDB output of the same packing, by gemmi's CIF
parser (and OpenMM's PDBxFile), for tests/cli/pack_test.sh formats.

Usage: pack_formats_check.py [--exact-bonds] [--same-conect A.pdb B.pdb] OUT.cif OUT.pdb [OUT2.cif OUT2.pdb ...]
For each pair (one process for all: the tests' time), per atom, in order: coordinates, atom name, element (gemmi's reading of the PDB), chain and
residue number equal the PDB's columns (22, 23-26; a blank chain is mmCIF's ''), one residue of
gemmi per residue of the PDB. Bonds: the _struct_conn rows are covale, as many as the PDB's
distinct CONECT pairs; with --exact-bonds (atom names unique within residues), the rows' partners
(label_asym_id, label_seq_id, atom name, looked up in _atom_site) are exactly the CONECT pairs,
and OpenMM's PDBxFile loads as many bonds as OpenMM's PDBFile reads from the PDB's CONECT.
--same-conect A.pdb B.pdb: the two PDBs' CONECT records bond the same pairs of atoms.
"""
import sys
import warnings

import gemmi


def pdb_atoms(path):
    atoms, serial_index, bonds = [], {}, set()
    for line in open(path):
        if line.startswith(("ATOM  ", "HETATM")):
            line = line.rstrip("\n").ljust(80)
            serial_index[int(line[6:11])] = len(atoms)
            atoms.append((float(line[30:38]), float(line[38:46]), float(line[46:54]),
                          line[12:16].strip(), line[21].strip(), int(line[22:26])))
        elif line.startswith("CONECT"):
            line = line.rstrip("\n").ljust(31)
            a = serial_index[int(line[6:11])]
            for c in range(11, 31, 5):
                if line[c:c + 5].strip():
                    b = serial_index[int(line[c:c + 5])]
                    bonds.add((min(a, b), max(a, b)))
    return atoms, bonds


def check_pair(cif, pdb, exact):
    atoms, conect = pdb_atoms(pdb)
    block = gemmi.cif.read(cif).sole_block()
    site = block.find("_atom_site.", ["Cartn_x", "Cartn_y", "Cartn_z", "label_atom_id", "auth_asym_id",
                                      "auth_seq_id", "type_symbol", "label_asym_id", "label_seq_id"])
    assert len(site) == len(atoms), f"{len(site)} atoms in the mmCIF, {len(atoms)} in the PDB"
    elements = [a.element.name.upper() for ch in gemmi.read_structure(pdb)[0] for r in ch for a in r]
    key = {}
    for i, (row, a) in enumerate(zip(site, atoms)):
        x, y, z = (float(row[k]) for k in range(3))
        got = (round(x, 3), round(y, 3), round(z, 3), gemmi.cif.as_string(row[3]),
               gemmi.cif.as_string(row[4]), int(row[5]))
        assert got == a, f"atom {i + 1}: mmCIF {got} != PDB {a}"
        assert row[6] == elements[i], f"atom {i + 1}: element {row[6]} != {elements[i]}"
        key.setdefault((row[7], row[8], gemmi.cif.as_string(row[3])), i)
    st = gemmi.read_structure(cif)
    residues = sum(len(ch) for ch in st[0])
    pdb_residues = len({(a[4], a[5], i) for i, a in enumerate(atoms)
                        if i == 0 or (a[4], a[5]) != (atoms[i - 1][4], atoms[i - 1][5])})
    assert residues == pdb_residues, f"gemmi reads {residues} residues, the PDB has {pdb_residues}"
    conn = block.find("_struct_conn.", ["conn_type_id", "ptnr1_label_asym_id", "ptnr1_label_seq_id",
                                        "ptnr1_label_atom_id", "ptnr2_label_asym_id",
                                        "ptnr2_label_seq_id", "ptnr2_label_atom_id"])
    assert all(r[0] == "covale" for r in conn), "a _struct_conn row that is not covale"
    assert len(conn) == len(conect), f"{len(conn)} _struct_conn rows, {len(conect)} CONECT bonds"
    assert len(st.connections) == len(conect), "gemmi reads another number of connections"
    if exact:
        pairs = set()
        for r in conn:
            a = key[(r[1], r[2], gemmi.cif.as_string(r[3]))]
            b = key[(r[4], r[5], gemmi.cif.as_string(r[6]))]
            pairs.add((min(a, b), max(a, b)))
        assert pairs == conect, "the _struct_conn partners are not the CONECT pairs"
        from openmm.app import PDBFile, PDBxFile
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            n_cif = PDBxFile(cif).topology.getNumBonds()
            n_pdb = PDBFile(pdb).topology.getNumBonds()
        assert n_cif == n_pdb == len(conect), f"OpenMM: {n_cif} bonds from the mmCIF, {n_pdb} from the PDB, {len(conect)} CONECT pairs"
    return (f"{len(atoms)} atoms, {residues} residues, {len(conect)} bonds" + (" (exact, OpenMM too)" if exact else ""))



def main():
    args = sys.argv[1:]
    exact = "--exact-bonds" in args
    if exact:
        args.remove("--exact-bonds")
    if "--same-conect" in args:
        k = args.index("--same-conect")
        a, b = args[k + 1:k + 3]
        del args[k:k + 3]
        ca, cb = pdb_atoms(a)[1], pdb_atoms(b)[1]
        assert ca == cb and ca, f"CONECT of {a} ({len(ca)} pairs) and {b} ({len(cb)}) bond other atoms"
    results = [check_pair(args[k], args[k + 1], exact) for k in range(0, len(args), 2)]
    print("ok: " + "; ".join(results))


if __name__ == "__main__":
    main()
