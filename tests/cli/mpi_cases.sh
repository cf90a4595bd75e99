# Cases of cli_test.sh for runs over several processes (mpirun -np N declash vesicle ...;
# runs/distributed_solver.hpp), sourced by it. CMake registers them only for a build with MPI.
# mpirun oversubscribes the two cores here (--oversubscribe) and, as root in CI, needs Open
# MPI's two variables that allow it.

need_mpirun() {
    command -v mpirun >/dev/null || skip "mpirun is absent (Debian package openmpi-bin)"
    export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    # Processes wait for messages without spinning: four oversubscribed processes on two cores
    # would otherwise take turns at busy-waiting.
    export OMPI_MCA_mpi_yield_when_idle=1
}

# mpi N ARGS...: declash ARGS... in N processes of one thread each.
mpi() {
    local n=$1
    shift
    mpirun --oversubscribe -np "$n" "$DECLASH" "$@" --threads 1
}

# expect_same_for_ranks OUT REPORT ARGS...: the structure written by 1, 2, 3 and 4 processes is
# the bytes of one plain process (OUT); each report records its process count, every atom is
# owned by exactly one process, and several processes handed molecules over. Prints the
# migrations of the 4-process run.
expect_same_for_ranks() {
    local ref=$1 ref_report=$2
    shift 2
    local atoms
    atoms=$(json_get "$ref_report" atoms)
    for n in 1 2 3 4; do
        mpi "$n" vesicle "$@" -o "p$n.cif" --report "p$n.json" -q 2>err.txt ||
            fail "mpirun -np $n: exit $? ($(tail -n 3 err.txt))"
        cmp -s "$ref" "p$n.cif" || fail "mpirun -np $n wrote other bytes than one process ($*)"
        "$PYTHON" - "p$n.json" "$n" "$atoms" <<'PY' || fail "report of mpirun -np $n (see above)"
import json, sys
r = json.load(open(sys.argv[1]))
n, atoms = int(sys.argv[2]), int(sys.argv[3])
p = r["processes"]
assert p["ranks"] == n, p["ranks"]
assert len(p["per_rank"]) == n
owned = sum(q["owned_atoms"] for q in p["per_rank"])
assert owned == atoms, (owned, atoms)
assert p["part_builds"] >= 1
if n > 1:
    assert p["migrations"] > 0, "no molecule changed process"
    assert all(q["halo_atoms"] > 0 for q in p["per_rank"])
    # The first and the last process hold only part of the scene (a middle slab's halo may
    # reach over all of a small one).
    assert all(q["owned_atoms"] + q["halo_atoms"] < atoms for q in (p["per_rank"][0], p["per_rank"][-1])), p["per_rank"]
if n == 4:
    print(p["migrations"])
PY
    done
}

# mpi_vesicle: a 300k-atom vesicle (about 110 iterations, with pose trials and jams broken; its
# 300 Å are wider than a part's halo, about 69 Å, so each process holds only part of it) in 1-4
# processes gives the bytes of one process.
case_mpi_vesicle() {
    need_popc
    need_mpirun
    "$DECLASH" vesicle --atoms 300000 --seed 3 -o ref.cif --report ref.json -q ||
        fail "one process: exit $?"
    [[ $(json_get ref.json converged) == true ]] || fail "the reference did not converge"
    expect_same_for_ranks ref.cif ref.json --atoms 300000 --seed 3 >/dev/null
    no_stray_files
}

# mpi_vesicle_water: the same vesicle with water and ions: a periodic box, the lipids fixed
# while the water is resolved, and many waters moving between processes; the lipids' bonds
# (_struct_conn) and a protein (its own residues and chains) in the file that every process
# writes its share of; a .gz output (process 0 writes it alone).
case_mpi_vesicle_water() {
    need_popc
    need_mpirun
    local bpti=$HERE/../../../shared/data/openmm_bpti.pdb
    [[ -r $bpti ]] || skip "../shared/data/openmm_bpti.pdb is absent"
    local run=(--atoms 30000 --water 8 --bonds)
    "$DECLASH" vesicle "${run[@]}" -o ref.cif --report ref.json -q || fail "one process: exit $?"
    grep -q "^_struct_conn.id" ref.cif || fail "the reference has no _struct_conn loop"
    local migrations
    migrations=$(expect_same_for_ranks ref.cif ref.json "${run[@]}")
    expect_py "waters handed over between 4 processes ($migrations)" 'int(a[0]) >= 100' "$migrations"
    mpi 2 vesicle "${run[@]}" -o p.cif.gz -q 2>err.txt || fail "-o .gz under 2 processes: exit $? ($(tail -n 3 err.txt))"
    zcat p.cif.gz | cmp -s - ref.cif || fail "-o .gz under 2 processes: other bytes than one process"
    "$DECLASH" vesicle --atoms 100000 --protein "$bpti:2" -o protein.cif -q || fail "with a protein, one process: exit $?"
    mpi 3 vesicle --atoms 100000 --protein "$bpti:2" -o protein3.cif -q 2>err.txt ||
        fail "with a protein, 3 processes: exit $? ($(tail -n 3 err.txt))"
    cmp -s protein.cif protein3.cif || fail "with a protein, 3 processes wrote other bytes than one process"
    no_stray_files
}

# mpi_failures: under mpirun, bad input exits 2 with its message and writes nothing; an
# existing file is kept; commands that do not split their work are refused; a process that
# fails (out of memory here: ulimit -v on process 1 only) stops every process with a message
# naming it, and nothing is written. (The limit: 250 MB. Since a process streams its share of the
# mmCIF to a file instead of holding it, 300 MB let process 1 finish; 280 MB was the most that
# still failed, on this machine.)
case_mpi_failures() {
    need_popc
    need_mpirun
    local rc=0
    mpi 2 vesicle --lipid missing.pdb --atoms 30000 -o no.cif -q >out.txt 2>err.txt || rc=$?
    [[ $rc -ne 0 ]] || fail "a missing lipid file: exit 0"
    grep -q "missing.pdb" err.txt || fail "a missing lipid file: no message naming it: $(head -n 3 err.txt)"
    [[ ! -e no.cif ]] || fail "a missing lipid file: no.cif was written"
    echo keep >kept.cif
    rc=0
    mpi 2 vesicle --atoms 30000 -o kept.cif -q >out.txt 2>err.txt || rc=$?
    [[ $rc -ne 0 ]] || fail "an existing output: exit 0"
    [[ $(cat kept.cif) == keep ]] || fail "an existing output was overwritten"
    rc=0
    mpi 2 check kept.cif >out.txt 2>err.txt || rc=$?
    [[ $rc -eq 2 ]] || fail "check under 2 processes: exit $rc, not 2"
    grep -q "only \`declash vesicle\`, \`pack\` and \`bilayer\` run over several processes" err.txt ||
        fail "check under 2 processes: no message: $(head -n 3 err.txt)"
    cat >limited.sh <<'SH'
#!/usr/bin/env bash
if [[ ${OMPI_COMM_WORLD_RANK:-0} == 1 ]]; then ulimit -v 250000; fi
exec "$@"
SH
    chmod +x limited.sh
    rc=0
    timeout 300 mpirun --oversubscribe -np 2 ./limited.sh "$DECLASH" vesicle --atoms 1000000 --threads 1 \
        -o big.cif --report big.json -q >out.txt 2>err.txt || rc=$?
    [[ $rc -ne 0 && $rc -ne 124 ]] || fail "a process out of memory: exit $rc"
    grep -q "declash (process 1 of 2): error: out of memory" err.txt ||
        fail "a process out of memory: no message naming it: $(head -n 5 err.txt)"
    [[ ! -e big.cif && ! -e big.json ]] || fail "a process out of memory: files were written"
    no_stray_files
}

# mpi_pack: declash pack in 1-4 processes writes the bytes of one process: 10,000 waters in a
# 70 Å periodic box (a halo of about 9 Å: each process holds a part), also as mmCIF and xyz
# (every process writes its share of the file's 4,096-atom chunks: add_stream_together), and
# Packmol's suite's mixture (water and urea in a box) and toy_with_fixed (fixed ions), and three
# waters far apart (a process with nothing in reach). Standard input is refused.
case_mpi_pack() {
    need_mpirun
    local suite=$HERE/../../../shared/packmol-suite
    [[ -d $suite/input_files ]] || skip "Packmol's suite is absent ($suite)"
    cat >box.inp <<INP
tolerance 2.0
filetype pdb
output box.pdb
seed 7
pbc 0. 0. 0. 70. 70. 70.
structure $suite/structure_files/water.pdb
  number 10000
end structure
INP
    "$DECLASH" pack box.inp -o ref.pdb --report ref.json -q || fail "one process: exit $?"
    for n in 1 2 3 4; do
        mpirun --oversubscribe -np "$n" "$DECLASH" pack box.inp -o "p$n.pdb" --report "p$n.json" --threads 1 -q \
            2>err.txt || fail "mpirun -np $n: exit $? ($(tail -n 3 err.txt))"
        cmp -s ref.pdb "p$n.pdb" || fail "mpirun -np $n: the water box differs from one process's"
        "$PYTHON" - "p$n.json" "$n" <<'PY' || fail "report of mpirun -np $n (see above)"
import json, sys
p = json.load(open(sys.argv[1]))["processes"]
n = int(sys.argv[2])
assert p["ranks"] == n and sum(q["owned_atoms"] for q in p["per_rank"]) == 30000, p
if n > 1:
    assert p["migrations"] > 0
    assert all(q["owned_atoms"] + q["halo_atoms"] < 30000 for q in p["per_rank"]), p["per_rank"]
PY
    done
    for ext in cif xyz; do
        "$DECLASH" pack box.inp -o "ref.$ext" -q || fail "one process, .$ext: exit $?"
        for n in 2 3; do
            mpirun --oversubscribe -np "$n" "$DECLASH" pack box.inp -o "p$n.$ext" --threads 1 -q 2>err.txt ||
                fail "mpirun -np $n, .$ext: exit $? ($(tail -n 3 err.txt))"
            cmp -s "ref.$ext" "p$n.$ext" || fail "mpirun -np $n: the water box's .$ext differs from one process's"
        done
    done
    for inp in mixture toy_with_fixed; do
        (cd "$suite" && "$DECLASH" pack "input_files/$inp.inp" -o "$T/$inp.pdb" -q) || fail "$inp: one process: exit $?"
        for n in 2 3; do
            (cd "$suite" && mpirun --oversubscribe -np "$n" "$DECLASH" pack "input_files/$inp.inp" -o "$T/$inp-$n.pdb" \
                --threads 1 -q) 2>err.txt || fail "$inp: mpirun -np $n: exit $? ($(tail -n 3 err.txt))"
            cmp -s "$inp.pdb" "$inp-$n.pdb" || fail "$inp: mpirun -np $n differs from one process"
        done
    done
    # Three waters along a 200 Å box in 4 processes: the last holds nothing at all.
    cat >few.inp <<INP
tolerance 2.0
filetype pdb
output few.pdb
structure $suite/structure_files/water.pdb
  number 3
  inside box 0. 0. 0. 200. 4. 4.
end structure
INP
    "$DECLASH" pack few.inp -q || fail "few: one process: exit $?"
    mpirun --oversubscribe -np 4 "$DECLASH" pack few.inp -o few4.pdb --report few4.json --threads 1 -q 2>err.txt ||
        fail "few: mpirun -np 4: exit $? ($(tail -n 3 err.txt))"
    cmp -s few.pdb few4.pdb || fail "few: mpirun -np 4 differs from one process"
    expect_py "few: a process with an empty part" \
        'any(q["owned_atoms"] + q["halo_atoms"] == 0 for q in __import__("json").load(open(a[0]))["processes"]["per_rank"])' few4.json
    local rc=0
    mpirun --oversubscribe -np 2 "$DECLASH" pack -o stdin.pdb <box.inp >out.txt 2>err.txt || rc=$?
    [[ $rc -ne 0 ]] || fail "standard input under 2 processes: exit 0"
    grep -q "give the input as a file" err.txt || fail "standard input under 2 processes: $(head -n 3 err.txt)"
    [[ ! -e stdin.pdb ]] || fail "standard input under 2 processes: stdin.pdb was written"
    no_stray_files
}

# mpi_bilayer: declash bilayer (tiles, water, ions) in 1-3 processes writes one process's bytes,
# as PDB and mmCIF, and as GROMACS's .gro and .top where charmm27.ff is there (every process
# writes its share of the structure file: add_stream_together).
case_mpi_bilayer() {
    need_popc
    need_mpirun
    "$DECLASH" bilayer --size 126x132 --water 10 --salt 0.15 -o ref.pdb -q || fail "one process: exit $?"
    for n in 1 2 3; do
        mpirun --oversubscribe -np "$n" "$DECLASH" bilayer --size 126x132 --water 10 --salt 0.15 -o "p$n.pdb" \
            --report "p$n.json" --threads 1 -q 2>err.txt || fail "mpirun -np $n: exit $? ($(tail -n 3 err.txt))"
        cmp -s ref.pdb "p$n.pdb" || fail "mpirun -np $n: the bilayer differs from one process's"
        expect_eq "ranks in the report" "$("$PYTHON" -c 'import json, sys; print(json.load(open(sys.argv[1]))["processes"]["ranks"])' "p$n.json")" "$n"
    done
    local exts=(cif)
    if [[ -d /usr/share/gromacs/top/charmm27.ff ]]; then
        exts+=(gro)
    elif [[ ${CI:-} == true ]]; then
        fail "GROMACS's charmm27.ff is absent (scripts/install.sh installs gromacs): the .gro case cannot run"
    fi
    for ext in "${exts[@]}"; do
        "$DECLASH" bilayer --size 63x66 --water 10 --salt 0.15 -o "ref.$ext" -q || fail "one process, .$ext: exit $?"
        mpirun --oversubscribe -np 2 "$DECLASH" bilayer --size 63x66 --water 10 --salt 0.15 -o "p2.$ext" --threads 1 -q \
            2>err.txt || fail "mpirun -np 2, .$ext: exit $? ($(tail -n 3 err.txt))"
        cmp -s "ref.$ext" "p2.$ext" || fail "mpirun -np 2: the bilayer's .$ext differs from one process's"
        [[ $ext != gro ]] || cmp -s ref.top p2.top || fail "mpirun -np 2: the .top differs from one process's"
    done
    no_stray_files
}
