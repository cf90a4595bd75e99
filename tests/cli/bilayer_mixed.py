#!/usr/bin/python3
"""Mixed leaflets of `declash bilayer` (issue 22 item 1): POPC:POPE 1:1 in both leaflets, one tile
of OpenMM's POPC patch (128 lipids, 63 x 66 Å at 65 Å² per lipid), 10 Å of water; and POPC:DOPC
over POPE on one tile of the DOPC patch.

Before the PE lipids were grafted onto the tiled PC lipids (src/builders/bilayer.cpp,
graft_species), this mixture jammed: 146 pairs under 1.8 Å after 7,034 iterations at 2 x 2 tiles.
Checked here, each by a tool that is not declash:
- the run succeeds, and tools/independent_check.py finds no pair under 1.8 Å at the minimum image;
- each leaflet holds exactly half POPC, half POPE (by their atoms, split by the P atoms' z);
- the species are mixed, not in blocks: the fraction of a POPE's 6 nearest same-leaflet
  neighbours that are POPE is within 0.2 of the 0.5 a random mixture gives;
- the grafted POPE's amine keeps the shape of OpenMM's own POPE patch: every N-H bond and
  H-N-C12 and H-N-H angle within the range of the patch's 128 lipids (0.02 Å, 3 degrees of
  slack; gemmi reads both files);
- POPC over POPE with 10 Å of water (the lower leaflet tiled from the POPC patch, its POPE
  grafted) rests clash-free by the independent checker, all POPC above, all POPE below;
- POPC:DOPC 1:1 over POPE, one tile of OpenMM's DOPC patch with 10 Å of water: both leaflets are
  tiled from the DOPC patch (the one species onto which POPC and POPE can be grafted: DOPC has all
  their heavy atoms), POPC and POPE grafted. Before, POPC took random conformers of its own patch
  in the DOPC slots, and such mixtures jammed (--size 126x132 --upper POPC:0.5,DOPC:0.5: 3,000
  iterations without rest). The notes and the report's bilayer.tiled_from say DOPC. It rests clash-free by the independent checker, with 32 POPC and 32
  DOPC above and 64 POPE below, and each grafted POPC keeps its shape where the graft made new
  atoms: its bonds within 0.3 Å of the POPC patch's (C39-C310 takes DOPC's double bond, about
  0.2 Å shorter), and no two hydrogens of one carbon closer than in the POPC patch less 0.1 Å
  (DOPC's in-plane H10X was 0.6-1.1 Å from POPC's added H10Y before they were set together);
- OpenMM's charmm36.xml matches every residue of both models to its template (the grafted POPE
  and POPC included) and each minimises to a negative energy, as the pure POPC bilayer does
  (tests/cli/bilayer_openmm.py).

Usage: bilayer_mixed.py PATH/TO/declash. Exit 0 pass, 1 fail, 77 skipped (gemmi, numpy or OpenMM
absent; under CI=true that fails instead).
"""
import json
import os
import subprocess
import sys
import tempfile

from bilayer_openmm import skip  # the same folder: SKIP (exit 77), or FAIL under CI=true

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def fail(why):
    print(f"FAIL: {why}")
    sys.exit(1)


def canonical(name):
    """An atom name as the PDB's newer habit writes it: OpenMM's DOPC.pdb writes C210 as 0C21."""
    return name[1:] + name[0] if len(name) == 4 and name[0].isdigit() else name


def angle(a, b, c, np):
    u, v = a - b, c - b
    return float(np.degrees(np.arccos(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v)))))


def amine(res, np):
    """A POPE residue's N-H lengths (Å) and H-N-C12, H-N-H angles (degrees); None if it has no
    amine."""
    n = res.find_atom("N", "*")
    c12 = res.find_atom("C12", "*")
    hs = [a for a in res if a.name in ("HN1", "HN2", "HN3")]
    if n is None or c12 is None or len(hs) != 3:
        return None
    N = np.array(n.pos.tolist())
    C = np.array(c12.pos.tolist())
    H = [np.array(h.pos.tolist()) for h in hs]
    return {"N-H": [float(np.linalg.norm(h - N)) for h in H],
            "H-N-C12": [angle(h, N, C, np) for h in H],
            "H-N-H": [angle(H[i], N, H[j], np) for i in range(3) for j in range(i + 1, 3)]}


def main():
    declash = sys.argv[1]
    try:
        import numpy as np
        import gemmi
        import openmm as mm
        from openmm import app, unit
    except ImportError as e:
        skip(f"numpy, gemmi or OpenMM: {e}")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "mixed.pdb")
        run = subprocess.run([declash, "bilayer", "--size", "63x66", "--upper", "POPC:0.5,POPE:0.5",
                              "--water", "10", "--seed", "3", "-o", out, "--report", os.path.join(tmp, "r.json")],
                             capture_output=True, text=True)
        print(run.stderr[-800:])
        if run.returncode != 0:
            fail(f"declash bilayer exited {run.returncode}")
        check = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "independent_check.py"),
                                "--tolerance", "1.8", "--periodic", out], capture_output=True, text=True)
        if check.returncode != 0:
            fail(f"independent_check.py: {check.stderr}")
        verdict = json.loads(check.stdout.strip().splitlines()[-1])
        print("independent check:", verdict["clash_pairs"], "pairs, min distance", verdict["min_distance"])
        if verdict["clash_pairs"] != 0:
            fail(f"{verdict['clash_pairs']} pairs under 1.8 Å")

        # The amine's shape in OpenMM's own equilibrated POPE patch: the bounds for the grafts.
        patch = gemmi.read_structure(os.path.join(os.path.dirname(app.__file__), "data", "POPE.pdb"))
        own = {"N-H": [], "H-N-C12": [], "H-N-H": []}
        for ch in patch[0]:
            for res in ch:
                g = amine(res, np)
                if g:
                    for k in own:
                        own[k] += g[k]
        bounds = {k: (min(v) - (0.02 if k == "N-H" else 3.0), max(v) + (0.02 if k == "N-H" else 3.0)) for k, v in own.items()}
        print("the patch's own amines:", {k: (round(lo, 2), round(hi, 2)) for k, (lo, hi) in bounds.items()})
        st = gemmi.read_structure(out)
        lipids = {"upper": [], "lower": []}
        amine_bad = []
        for ch in st[0]:
            for res in ch:
                # The PDB names both residues POP (the patches' own name); PE is the one with an
                # amine (HN1), PC the one with the choline's methyls (C13).
                atoms = {a.name for a in res}
                kind = "POPE" if "HN1" in atoms else "POPC" if "C13" in atoms and "P" in atoms else None
                if kind is None:
                    continue
                p = res.find_atom("P", "*")
                if p is None:
                    fail(f"{res.name} {res.seqid} has no P")
                side = "upper" if p.pos.z > 0 else "lower"
                lipids[side].append((kind, np.array([p.pos.x, p.pos.y])))
                if kind == "POPE":
                    g = amine(res, np)
                    if not g:
                        fail(f"POPE {res.seqid}: no N, C12 or three amine hydrogens")
                    for k, values in g.items():
                        amine_bad += [f"{k} {v:.2f}" for v in values if not bounds[k][0] <= v <= bounds[k][1]]
        if amine_bad:
            fail(f"grafted amines out of shape: {amine_bad[:6]}")
        cell = st.cell
        box = np.array([cell.a, cell.b])
        for side, items in lipids.items():
            names = [n for n, _ in items]
            pe = names.count("POPE")
            print(f"{side}: {len(names)} lipids, {pe} POPE")
            if len(names) == 0 or pe * 2 != len(names):
                fail(f"{side} leaflet: {pe} POPE of {len(names)}, not half")
            xy = np.array([p for _, p in items])
            same = []
            for i, (name, p) in enumerate(items):
                if name != "POPE":
                    continue
                d = xy - p
                d -= box * np.round(d / box)
                near = np.argsort((d * d).sum(axis=1))[1:7]
                same.append(sum(names[k] == "POPE" for k in near) / 6)
            mean_same = float(np.mean(same))
            print(f"{side}: a POPE's 6 nearest neighbours are POPE at {mean_same:.2f} (random: 0.5)")
            if abs(mean_same - 0.5) > 0.2:
                fail(f"{side} leaflet: species in blocks ({mean_same:.2f} of a POPE's neighbours are POPE)")

        # POPC over POPE with water: the lower leaflet is tiled from the POPC patch too, its POPE
        # grafted (before, the POPE patch was cut at the POPC tiles' edges and this jammed: 218
        # pairs after 3,000 iterations).
        asym = os.path.join(tmp, "asym.pdb")
        run = subprocess.run([declash, "bilayer", "--size", "63x66", "--upper", "POPC", "--lower", "POPE",
                              "--water", "10", "-o", asym], capture_output=True, text=True)
        if run.returncode != 0:
            print(run.stderr[-800:])
            fail(f"POPC over POPE: declash bilayer exited {run.returncode}")
        check = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "independent_check.py"),
                                "--tolerance", "1.8", "--periodic", asym], capture_output=True, text=True)
        verdict = json.loads(check.stdout.strip().splitlines()[-1])
        print("POPC over POPE, independent check:", verdict["clash_pairs"], "pairs")
        if verdict["clash_pairs"] != 0:
            fail(f"POPC over POPE: {verdict['clash_pairs']} pairs under 1.8 Å")
        sides = {"upper": set(), "lower": set()}
        for ch in gemmi.read_structure(asym)[0]:
            for res in ch:
                atoms = {a.name for a in res}
                kind = "POPE" if "HN1" in atoms else "POPC" if "C13" in atoms and "P" in atoms else None
                if kind:
                    sides["upper" if res.find_atom("P", "*").pos.z > 0 else "lower"].add(kind)
                if kind == "POPE":
                    g = amine(res, np)
                    bad = [v for k, vs in g.items() for v in vs if not bounds[k][0] <= v <= bounds[k][1]]
                    if bad:
                        fail(f"POPC over POPE: a grafted amine out of shape {bad}")
        print("POPC over POPE: species by leaflet", sides)
        if sides != {"upper": {"POPC"}, "lower": {"POPE"}}:
            fail(f"POPC over POPE: leaflets hold {sides}")

        # POPC:DOPC over POPE: tiled from the DOPC patch, POPC and POPE grafted onto it.
        dopc = os.path.join(tmp, "dopc.pdb")
        run = subprocess.run([declash, "bilayer", "--size", "62x67", "--upper", "POPC:0.5,DOPC:0.5", "--lower", "POPE",
                              "--water", "10", "-o", dopc, "--report", os.path.join(tmp, "dopc.json")],
                             capture_output=True, text=True)
        print(run.stderr[-600:])
        if run.returncode != 0:
            fail(f"POPC:DOPC over POPE: declash bilayer exited {run.returncode}")
        if "tiled from the DOPC patch" not in run.stderr:
            fail("POPC:DOPC over POPE: no note that the leaflets are tiled from the DOPC patch")
        tiled_from = json.load(open(os.path.join(tmp, "dopc.json")))["bilayer"]["tiled_from"]
        if tiled_from != {"upper": "DOPC", "lower": "DOPC"}:
            fail(f"POPC:DOPC over POPE: the report says the leaflets are tiled from {tiled_from}")
        check = subprocess.run([sys.executable, os.path.join(ROOT, "tools", "independent_check.py"),
                                "--tolerance", "1.8", "--periodic", dopc], capture_output=True, text=True)
        verdict = json.loads(check.stdout.strip().splitlines()[-1])
        print("POPC:DOPC over POPE, independent check:", verdict["clash_pairs"], "pairs, min distance", verdict["min_distance"])
        if verdict["clash_pairs"] != 0:
            fail(f"POPC:DOPC over POPE: {verdict['clash_pairs']} pairs under 1.8 Å")
        own_popc = gemmi.read_structure(os.path.join(os.path.dirname(app.__file__), "data", "POPC.pdb"))
        ref = next(iter(own_popc[0][0]))
        bonds = [(a.name, b.name, a.pos.dist(b.pos)) for i, a in enumerate(ref) for b in list(ref)[i + 1:]
                 if a.pos.dist(b.pos) < (1.2 if "H" in (a.element.name, b.element.name) else 1.75)]
        pairs = lambda res: [(a, b) for a in res if a.element.name == "H" for b in res  # noqa: E731
                             if b.element.name == "H" and a.name < b.name and a.name[:-1] == b.name[:-1] and len(a.name) > 2]
        own_hh = min(a.pos.dist(b.pos) for ch in own_popc[0] for res in ch for a, b in pairs(res))
        counts = {}
        worst_bond, worst_hh = 0.0, 9.0
        for ch in gemmi.read_structure(dopc)[0]:
            for res in ch:
                atoms = {canonical(a.name) for a in res}
                kind = ("DOPC" if "C318" in atoms else "POPE" if "HN1" in atoms else
                        "POPC" if "C316" in atoms and "C13" in atoms else None)
                if kind is None:
                    continue
                side = "upper" if res.find_atom("P", "*").pos.z > 0 else "lower"
                counts[(side, kind)] = counts.get((side, kind), 0) + 1
                if kind != "POPC":
                    continue
                for a, b, d in bonds:
                    worst_bond = max(worst_bond, abs(res.find_atom(a, "*").pos.dist(res.find_atom(b, "*").pos) - d))
                worst_hh = min([worst_hh] + [a.pos.dist(b.pos) for a, b in pairs(res)])
        print(f"POPC:DOPC over POPE: {counts}; grafted POPC: bonds within {worst_bond:.2f} Å of the patch's, "
              f"closest geminal hydrogens {worst_hh:.2f} Å (POPC patch {own_hh:.2f})")
        if counts != {("upper", "POPC"): 32, ("upper", "DOPC"): 32, ("lower", "POPE"): 64}:
            fail(f"POPC:DOPC over POPE: leaflets hold {counts}")
        if worst_bond > 0.3:
            fail(f"a grafted POPC bond is {worst_bond:.2f} Å from the POPC patch's")
        if worst_hh < own_hh - 0.1:
            fail(f"two hydrogens of one carbon of a grafted POPC are {worst_hh:.2f} Å apart (POPC patch: {own_hh:.2f})")

        ff = app.ForceField("charmm36.xml", "charmm36/water.xml")
        names = [mm.Platform.getPlatform(i).getName() for i in range(mm.Platform.getNumPlatforms())]
        if "CPU" not in names:
            skip("OpenMM's CPU platform (Debian's libopenmm-plugins)")
        for model in (out, dopc):
            pdb = app.PDBFile(model)
            try:
                system = ff.createSystem(pdb.topology, nonbondedMethod=app.PME, nonbondedCutoff=1.0 * unit.nanometer,
                                         constraints=None, rigidWater=False)
            except Exception as e:
                fail(f"OpenMM's charmm36 did not match {os.path.basename(model)}: {e}")
            ctx = mm.Context(system, mm.VerletIntegrator(0.001), mm.Platform.getPlatformByName("CPU"),
                             {"Threads": str(os.cpu_count() or 1)})
            ctx.setPositions(pdb.positions)
            mm.LocalEnergyMinimizer.minimize(ctx, 10.0, 20)
            energy = ctx.getState(getEnergy=True).getPotentialEnergy().value_in_unit(unit.kilojoule_per_mole)
            print(f"{os.path.basename(model)}: minimised energy {energy:.0f} kJ/mol")
            if not np.isfinite(energy) or energy >= 0:
                fail(f"{os.path.basename(model)}: minimised energy {energy} kJ/mol is not negative")
    print("PASS")


if __name__ == "__main__":
    main()
