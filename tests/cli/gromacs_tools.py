#!/usr/bin/env python3
"""Helpers of tests/cli/gromacs_test.sh, independent of declash's code (standard library; OpenMM
for the minimisation where GROMACS's mdrun cannot run).

  terms TOP NAME                      counts of a [ moleculetype ]'s terms (JSON)
  compare TOP_A NAME_A TOP_B NAME_B   the two moleculetypes have the same atoms (names, types,
                                      charges in order) and the same sets of bonds, pairs, angles,
                                      proper and improper dihedrals; exit 1 if not
  residue GRO RESNAME OUT.pdb         the first residue RESNAME of a .gro as a PDB (for pdb2gmx)
  patch PATCH.pdb RESNAME FFDIR OUT.gro
                                      OpenMM's equilibrated patch in the force field's naming and
                                      atom order (each lipid matched to the rtp residue RESNAME by
                                      its bond graph, this script's own matcher; HOH -> SOL OW HW1
                                      HW2); prints "RESNAME lipids SOL waters"
  fmax MDRUN.log                      the "Maximum force" of a GROMACS minimisation
  openmm_em GRO TOP ITERATIONS TOPDIR the largest force (kJ/mol/nm) after OpenMM's minimiser on the
                                      GROMACS files (flexible water, PME 1.2 nm, switch 1.0 nm)
"""
import json
import math
import re
import sys


def sections(path, name):
    """The lines of each section of moleculetype NAME: {section: [words...]}."""
    out, section, current = {}, None, None
    for raw in open(path):
        line = raw.split(';')[0].strip()
        if not line or line.startswith('#'):
            continue
        m = re.match(r'\[\s*(\w+)\s*\]', line)
        if m:
            section = m.group(1)
            if section == 'moleculetype':
                current = None
            continue
        if section == 'moleculetype':
            current = line.split()[0]
            continue
        if current == name and section:
            key = section
            w = line.split()
            if section == 'dihedrals':
                key = 'impropers' if w[4] in ('2', '4') else 'dihedrals'
            out.setdefault(key, []).append(w)
    return out


def terms(path, name):
    s = sections(path, name)
    if 'atoms' not in s:
        raise SystemExit(f'{path}: no moleculetype {name}')
    atoms = [(w[4], w[1], round(float(w[6]), 4)) for w in s['atoms']]
    norm = {}
    for key, n in (('bonds', 2), ('pairs', 2), ('angles', 3), ('dihedrals', 4), ('impropers', 4)):
        rows = [tuple(int(x) for x in w[:n]) for w in s.get(key, [])]
        if key == 'impropers':
            norm[key] = sorted(rows)
        else:
            norm[key] = sorted(min(r, r[::-1]) for r in rows)
    return atoms, norm


def counts(path, name):
    atoms, norm = terms(path, name)
    c = {'atoms': len(atoms), 'charge': round(sum(a[2] for a in atoms), 4)}
    c.update({k: len(v) for k, v in norm.items()})
    return c


def read_rtp(ffdir, resname):
    masses = {}
    for raw in open(f'{ffdir}/atomtypes.atp'):
        w = raw.split(';')[0].split()
        if len(w) >= 2:
            masses[w[0]] = float(w[1])
    elements = {1: 'H', 12: 'C', 14: 'N', 16: 'O', 31: 'P', 32: 'S'}
    atoms, bonds, section, inside = [], [], None, False
    for raw in open(f'{ffdir}/lipids.rtp'):
        line = raw.split(';')[0].strip()
        if not line:
            continue
        m = re.match(r'\[\s*(\w+)\s*\]', line)
        if m:
            if m.group(1) not in ('atoms', 'bonds', 'impropers', 'bondedtypes'):
                inside = m.group(1) == resname
            section = m.group(1)
            continue
        if not inside:
            continue
        w = line.split()
        if section == 'atoms':
            atoms.append((w[0], elements[round(masses[w[1]])]))
        elif section == 'bonds':
            bonds.append((w[0], w[1]))
    index = {a[0]: i for i, a in enumerate(atoms)}
    return [a[0] for a in atoms], [a[1] for a in atoms], [(index[a], index[b]) for a, b in bonds]


def match(el_a, bonds_a, el_b, bonds_b):
    """An isomorphism a -> b of two element-labelled graphs (refined colours, then backtracking)."""
    n = len(el_a)
    assert len(el_b) == n and len(bonds_a) == len(bonds_b), 'atom or bond counts differ'
    nb = [set() for _ in range(2 * n)]
    for i, j in bonds_a:
        nb[i].add(j); nb[j].add(i)
    for i, j in bonds_b:
        nb[n + i].add(n + j); nb[n + j].add(n + i)
    colour = list(el_a) + list(el_b)
    while True:
        new = [(colour[i], tuple(sorted(colour[j] for j in nb[i]))) for i in range(2 * n)]
        table = {k: c for c, k in enumerate(sorted(set(new)))}
        new = [table[k] for k in new]
        if len(set(new)) == len(set(colour)):
            colour = new
            break
        colour = new
    order, seen = [], set()
    for s in range(n):
        if s in seen:
            continue
        seen.add(s); queue = [s]
        while queue:
            a = queue.pop(0); order.append(a)
            for j in sorted(nb[a]):
                if j not in seen:
                    seen.add(j); queue.append(j)
    image, used = {}, set()
    sys.setrecursionlimit(10000)

    def place(k):
        if k == n:
            return True
        a = order[k]
        for c in range(n, 2 * n):
            if c in used or colour[c] != colour[a]:
                continue
            if all(image[j] in nb[c] for j in nb[a] if j in image):
                image[a] = c; used.add(c)
                if place(k + 1):
                    return True
                del image[a]; used.discard(c)
        return False
    assert place(0), 'the bond graphs differ'
    return [image[i] - n for i in range(n)]


def read_pdb(path):
    atoms, serial_index, conect, cryst = [], {}, [], None
    for line in open(path):
        if line.startswith('CRYST1'):
            cryst = [float(line[6:15]), float(line[15:24]), float(line[24:33])]
        if line.startswith(('ATOM', 'HETATM')):
            serial_index[int(line[6:11])] = len(atoms)
            el = line[76:78].strip() or line[12:16].strip()[0]
            atoms.append({'name': line[12:16].strip(), 'res': line[17:21].strip(), 'resseq': line[22:26],
                          'chain': line[21], 'el': el.upper(),
                          'xyz': [float(line[30:38]), float(line[38:46]), float(line[46:54])]})
        if line.startswith('CONECT'):
            fields = [line[i:i + 5] for i in range(6, len(line.rstrip()), 5)]
            s = [int(f) for f in fields if f.strip()]
            conect += [(s[0], t) for t in s[1:]]
    bonds = {tuple(sorted((serial_index[a], serial_index[b]))) for a, b in conect}
    return atoms, bonds, cryst


def gro_line(resnr, resname, name, serial, xyz_angstrom):
    x, y, z = (v / 10 for v in xyz_angstrom)
    return '%5d%-5s%5s%5d%8.3f%8.3f%8.3f\n' % (resnr % 100000, resname, name, serial % 100000, x, y, z)


def patch(pdb, resname, ffdir, out):
    atoms, bonds, cryst = read_pdb(pdb)
    names, elements, rtp_bonds = read_rtp(ffdir, resname)
    residues = []  # lists of atom indices
    for i, a in enumerate(atoms):
        key = (a['chain'], a['resseq'], a['res'])
        if not residues or residues[-1][0] != key:
            residues.append((key, []))
        residues[-1][1].append(i)
    lines, serial, resnr, lipids, waters = [], 0, 0, 0, 0
    mapping_of = {}
    for key, idx in residues:
        resnr += 1
        if key[2] == 'HOH':
            o = [i for i in idx if atoms[i]['el'] == 'O']
            h = [i for i in idx if atoms[i]['el'] == 'H']
            for name, i in zip(('OW', 'HW1', 'HW2'), o + h):
                serial += 1
                lines.append(gro_line(resnr, 'SOL', name, serial, atoms[i]['xyz']))
            waters += 1
            continue
        local = {g: k for k, g in enumerate(idx)}
        el = [atoms[i]['el'] for i in idx]
        bl = [(local[a], local[b]) for a, b in bonds if a in local and b in local]
        signature = tuple(atoms[i]['name'] for i in idx)
        if signature not in mapping_of:  # the same naming and order: the same map
            mapping_of[signature] = match(elements, rtp_bonds, el, bl)
        for k, f in enumerate(mapping_of[signature]):
            serial += 1
            lines.append(gro_line(resnr, resname, names[k], serial, atoms[idx[f]]['xyz']))
        lipids += 1
    with open(out, 'w') as f:
        f.write(f'OpenMM patch {pdb} in {resname} naming\n{serial}\n')
        f.writelines(lines)
        f.write('%10.5f%10.5f%10.5f\n' % tuple(c / 10 for c in cryst))
    print(resname, lipids, 'SOL', waters)


def residue(gro, resname, out):
    lines = open(gro).read().splitlines()[2:-1]
    first, rows = None, []
    for l in lines:
        if l[5:10].strip() != resname:
            continue
        if first is None:
            first = l[:5]
        if l[:5] != first:
            break
        x, y, z = (float(l[20 + 8 * k:28 + 8 * k]) * 10 for k in range(3))
        name = l[10:15].strip()
        rows.append('ATOM  %5d %-4s %-4s %4d    %8.3f%8.3f%8.3f  1.00  0.00\n' %
                    (len(rows) + 1, name if len(name) == 4 else ' ' + name, resname, 1, x, y, z))
    with open(out, 'w') as f:
        f.writelines(rows)
        f.write('END\n')


def fmax(log):
    text = open(log).read()
    m = re.findall(r'Maximum force\s*=\s*([-+0-9.eE]+|inf|nan)', text)
    if not m:
        raise SystemExit(f'{log}: no "Maximum force"')
    print(m[-1])


def openmm_em(gro, top, iterations, topdir):
    import openmm
    import openmm.app as app
    import openmm.unit as u
    g = app.GromacsGroFile(gro)
    t = app.GromacsTopFile(top, periodicBoxVectors=g.getPeriodicBoxVectors(), includeDir=topdir)
    system = t.createSystem(nonbondedMethod=app.PME, nonbondedCutoff=1.2 * u.nanometer,
                            switchDistance=1.0 * u.nanometer, constraints=None, rigidWater=False)
    platform = openmm.Platform.getPlatformByName('CPU')
    integrator = openmm.VerletIntegrator(0.001)
    context = openmm.Context(system, integrator, platform, {'Threads': '2'})
    context.setPositions(g.positions)
    openmm.LocalEnergyMinimizer.minimize(context, 0.0, int(iterations))
    state = context.getState(getForces=True, getEnergy=True)
    forces = state.getForces(asNumpy=True).value_in_unit(u.kilojoule_per_mole / u.nanometer)
    f = max(math.sqrt(float(v[0]) ** 2 + float(v[1]) ** 2 + float(v[2]) ** 2) for v in forces)
    print(f)


def main():
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == 'terms':
        print(json.dumps(counts(*args)))
    elif cmd == 'compare':
        a_atoms, a = terms(args[0], args[1])
        b_atoms, b = terms(args[2], args[3])
        print(json.dumps({'a': counts(args[0], args[1]), 'b': counts(args[2], args[3])}))
        if a_atoms != b_atoms:
            bad = [k for k, (p, q) in enumerate(zip(a_atoms, b_atoms)) if p != q][:5]
            raise SystemExit(f'the atoms differ (first at {bad})')
        for k in a:
            if a[k] != b[k]:
                raise SystemExit(f'the {k} differ: {len(a[k])} vs {len(b[k])}, '
                                 f'first only in A: {sorted(set(a[k]) - set(b[k]))[:3]}, only in B: {sorted(set(b[k]) - set(a[k]))[:3]}')
    elif cmd == 'residue':
        residue(*args)
    elif cmd == 'patch':
        patch(*args)
    elif cmd == 'fmax':
        fmax(*args)
    elif cmd == 'openmm_em':
        openmm_em(*args)
    else:
        raise SystemExit(f'unknown command {cmd}')


if __name__ == '__main__':
    main()
