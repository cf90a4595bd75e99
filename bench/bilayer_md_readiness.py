#!/usr/bin/python3
"""MD-readiness of `declash bilayer`, the heavy comparison (run by hand, not by the suite: about
10 minutes on a 2-core machine, most of it in OpenMM's constrained minimiser; the suite's
tests/cli/bilayer_openmm.py is the short MD check). Builds a solvated POPC bilayer of about 23,000 atoms (one tile
of OpenMM's patch at 65 Å² per lipid, 10 Å of water, 0.15 M NaCl), loads the PDB into OpenMM
(Debian's python3-simtk: charmm36.xml + charmm36/water.xml, every residue matched by a template),
creates the system with PME, minimises it, and asserts that the energy is finite and that the
largest force is no larger than in OpenMM's own equilibrated POPC patch after the same
minimisation (measured here too, as the reference).

Why that bound: the patch is an equilibrated MD frame of the same force field, so a model that
minimises to no larger forces is as ready for MD as the patch that OpenMM's addMembrane tiles.
Measured on this machine: the patch's largest force is 3488 kJ/mol/nm as it is and 2411-2561
after 10-200 minimiser iterations; the bilayer's 2371 after 1000.

Usage: /usr/bin/python3 bench/bilayer_md_readiness.py PATH/TO/declash. Exit 0 pass, 1 fail, 77 skipped (OpenMM's CPU platform,
libopenmm-plugins, is absent; under CI=true that fails instead).
"""
import os
import sys

# The suite's OpenMM test holds the shared parts: OpenMM's CPU platform, the one-tile bilayer.
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "cli"))
from bilayer_openmm import openmm_cpu, tile_bilayer  # noqa: E402

ITERATIONS = 100


def main():
    declash = sys.argv[1]
    np, mm, app, unit, platform, threads = openmm_cpu()
    patch = os.path.join(os.path.dirname(app.__file__), "data", "POPC.pdb")
    bilayer, ff = tile_bilayer(declash, app)

    def minimised_max_force(pdb, iterations):
        system = ff.createSystem(pdb.topology, nonbondedMethod=app.PME, nonbondedCutoff=1.0 * unit.nanometer,
                                 constraints=app.HBonds, rigidWater=True)
        context = mm.Context(system, mm.VerletIntegrator(0.001), platform, threads)
        context.setPositions(pdb.positions)
        context.applyConstraints(1e-6)
        mm.LocalEnergyMinimizer.minimize(context, 10.0, iterations)
        state = context.getState(getEnergy=True, getForces=True)
        energy = state.getPotentialEnergy().value_in_unit(unit.kilojoule_per_mole)
        forces = state.getForces(asNumpy=True).value_in_unit(unit.kilojoule_per_mole / unit.nanometer)
        return pdb.topology.getNumAtoms(), energy, float(np.linalg.norm(forces, axis=1).max())

    atoms, energy, fmax = minimised_max_force(bilayer, ITERATIONS)
    _, patch_energy, patch_fmax = minimised_max_force(app.PDBFile(patch), ITERATIONS)
    print(f"bilayer: {atoms} atoms, after {ITERATIONS} iterations E = {energy:.1f} kJ/mol, max |F| = {fmax:.1f} kJ/mol/nm")
    print(f"OpenMM's POPC patch: after {ITERATIONS} iterations E = {patch_energy:.1f} kJ/mol, max |F| = {patch_fmax:.1f} kJ/mol/nm")
    ok = True
    if not np.isfinite(energy) or energy >= 0:
        print("FAIL: the minimised energy is not finite and negative")
        ok = False
    if not fmax <= max(patch_fmax, 1000.0):
        print(f"FAIL: the largest force {fmax:.1f} exceeds the equilibrated patch's {patch_fmax:.1f} kJ/mol/nm")
        ok = False
    print("PASS" if ok else "FAIL")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
