# Cases of the streamed structure writers, sourced by cli_test.sh (its helpers: need_*, run_rc,
# no_stray_files, expect_eq). The writers format chunks of 4,096 atoms on the --threads threads
# (src/io/chunked_output.cpp); these outputs span many chunks.

# output_streaming: a 128k-atom vesicle (32 chunks) and a 75k-atom water box (19 chunks) as .cif,
# .pdb, .xyz and .pdb.gz are byte-identical with --threads 1 and 2 and with OMP_NUM_THREADS=1
# and 2; gemmi reads the .pdb and .cif as the atoms of the .xyz (parsed here: elements, and
# coordinates to the 0.001 Å the PDB holds) and the vesicle as one residue per molecule with
# serials 1..N; a write that fails (the file size limit, as a full disk) exits 2 naming the file
# and leaves neither it nor a temporary.
case_output_streaming() {
    need_popc
    need_checker
    local n rc
    for n in 1 2; do
        rc=0
        "$DECLASH" vesicle --radius 60 --max-iterations 2 --threads "$n" -q -o v$n.cif --report v$n.json || rc=$?
        [[ $rc -eq 0 || $rc -eq 1 ]] || fail "vesicle --threads $n exited $rc"
        rc=0
        OMP_NUM_THREADS=$n "$DECLASH" vesicle --radius 60 --max-iterations 2 -q -o v_omp$n.cif || rc=$?
        [[ $rc -eq 0 || $rc -eq 1 ]] || fail "vesicle with OMP_NUM_THREADS=$n exited $rc"
    done
    for f in v2.cif v_omp1.cif v_omp2.cif; do cmp v1.cif $f || fail "vesicle: v1.cif and $f differ"; done

    printf '%s\n' \
        'HETATM    1  O   HOH     1      10.203   7.604  12.673  1.00  0.00           O' \
        'HETATM    2  H1  HOH     1       9.626   6.787  12.673  1.00  0.00           H' \
        'HETATM    3  H2  HOH     1       9.626   8.420  12.673  1.00  0.00           H' \
        'CONECT    1    2    3' 'END' >water.pdb
    printf 'tolerance 2.0\nseed 3\noutput w.pdb\nstructure water.pdb\n  number 25000\n  inside box 0 0 0 160 160 160\nend structure\n' >w.inp
    local e
    for e in pdb xyz cif pdb.gz; do
        for n in 1 2; do
            run_rc rc "$DECLASH" pack w.inp -o "w$n.$e" --threads $n --max-iterations 200 -q
            expect_eq "pack -o w$n.$e: exit (stderr: $(tail -n 2 err.txt))" "$rc" 0
        done
        cmp "w1.$e" "w2.$e" || fail "pack .$e: --threads 1 and 2 differ"
        rc=0
        OMP_NUM_THREADS=1 "$DECLASH" pack w.inp -o "w_omp.$e" --threads 0 --max-iterations 200 -q || rc=$?
        expect_eq "pack -o w_omp.$e: exit" "$rc" 0
        cmp "w1.$e" "w_omp.$e" || fail "pack .$e: --threads 1 and OMP_NUM_THREADS=1 differ"
    done
    cmp <(gzip -dc w1.pdb.gz) w1.pdb || fail "w1.pdb.gz does not decompress to w1.pdb"

    "$PYTHON" - w1.xyz w1.pdb w1.cif v1.cif v1.json <<'PY' || fail "the outputs do not read back as the model"
import json, sys
import gemmi
xyz, pdb, cif, ves, report = sys.argv[1:]
lines = open(xyz).read().splitlines()
n = int(lines[0])
atoms = [l.split() for l in lines[2:]]
assert len(atoms) == n == 75000, (n, len(atoms))
def model_atoms(path):
    st = gemmi.read_structure(path)
    return [(a.element.name, a.pos) for ch in st[0] for r in ch for a in r]
for path, tol in ((pdb, 5.01e-4), (cif, 5.1e-4)):
    got = model_atoms(path)
    assert len(got) == n, (path, len(got))
    for (el, pos), a in zip(got, atoms):
        assert el.upper() == a[0].upper(), (path, el, a)
        for v, t in zip((pos.x, pos.y, pos.z), a[1:]):
            assert abs(v - float(t)) <= tol, (path, v, t)
st = gemmi.read_structure(ves)
r = json.load(open(report))
residues = [res for ch in st[0] for res in ch]
assert len(residues) == r["molecules"], (len(residues), r["molecules"])
assert sum(len(res) for res in residues) == r["atoms"]
doc = gemmi.cif.read(ves)
ids = list(doc.sole_block().find_values("_atom_site.id"))
assert ids == [str(i) for i in range(1, r["atoms"] + 1)]
asym = [res.subchain for res in residues]
assert len(set(asym)) == len(asym), "label_asym_id repeats"
print(f"ok: {n} atoms of pdb and cif as the xyz; vesicle {r['atoms']} atoms in {len(residues)} residues")
PY

    # A write that fails: the file size limit (SIGXFSZ ignored, so write() fails as on a full disk).
    for e in cif pdb xyz cif.gz; do
        rc=0
        (trap '' XFSZ; ulimit -f 256; exec "$DECLASH" pack w.inp -o "full.$e" --max-iterations 200 -q) 2>err.txt || rc=$?
        expect_eq "pack -o full.$e past the file size limit: exit" "$rc" 2
        grep -q "full.$e: write failed" err.txt || fail "full.$e: stderr: $(cat err.txt)"
        [[ ! -e full.$e ]] || fail "full.$e was left behind"
    done
    rc=0
    (trap '' XFSZ; ulimit -f 256; exec "$DECLASH" vesicle --radius 60 --max-iterations 0 -q -o full_v.cif) 2>err.txt || rc=$?
    expect_eq "vesicle past the file size limit: exit" "$rc" 2
    grep -q "full_v.cif: write failed" err.txt || fail "vesicle: stderr: $(cat err.txt)"
    [[ ! -e full_v.cif ]] || fail "full_v.cif was left behind"
    no_stray_files
    echo "ok: 1 and 2 threads identical; a failed write exits 2 and leaves nothing"
}
