# End-to-end cases of mixed membranes, clashscores and bad input to the readers; sourced by
# cli_test.sh (uses its helpers: fail, skip, need_checker, json_get, expect_eq, expect_refused ...).

# mixed_vesicle: a three-species vesicle (POPE's file names its residue POP, as POPC's does).
# The report's counts per species and leaflet are the largest-remainder split of each leaflet;
# the written file holds exactly those counts (read with gemmi: residue names, and the leaflet
# from whether the phosphorus lies outside or inside the lipid's centroid); the file is
# clash-free by `declash check` and the independent checker; 1 and 2 threads write the same bytes.
case_mixed_vesicle() {
    local f
    for f in POPC DOPC POPE; do
        [[ -r /usr/lib/python3/dist-packages/openmm/app/data/$f.pdb ]] ||
            skip "$f.pdb of Debian's python3-simtk is absent"
    done
    need_checker
    local mix=POPC:0.5,DOPC:0.3,POPE:0.2 n rc
    for n in 1 2; do
        rc=0
        "$DECLASH" vesicle --lipid "$mix" --lipids 400 --seed 3 --threads "$n" -q \
            -o "$T/m$n.cif" --report "$T/m$n.json" || rc=$?
        expect_eq "mixed vesicle --threads $n exit" "$rc" 0
    done
    cmp "$T/m1.cif" "$T/m2.cif" || fail "mixed vesicle: --threads 1 and --threads 2 outputs differ"
    "$PYTHON" - "$T/m1.json" "$T/m1.cif" "$mix" <<'PY' || fail "mixed vesicle counts (see above)"
import json, math, sys
import gemmi
report, cif, mix = json.load(open(sys.argv[1])), sys.argv[2], sys.argv[3]
want = {item.split(":")[0]: float(item.split(":")[1]) for item in mix.split(",")}
ves = report["vesicle"]
species = {s["name"]: s for s in ves["species"]}
assert list(species) == list(want), f"species {list(species)} != {list(want)}"
assert species["POPE"]["residue_in_file"] == "POP" == species["POPC"]["residue_in_file"]

def largest_remainder(total, fractions):
    exact = [f * total for f in fractions]
    counts = [math.floor(e) for e in exact]
    order = sorted(range(len(exact)), key=lambda i: -(exact[i] - counts[i]))
    for i in order[: total - sum(counts)]:
        counts[i] += 1
    return counts

for leaflet in ("outer", "inner"):
    total = ves[leaflet + "_lipids"]
    expected = largest_remainder(total, list(want.values()))
    got = [species[n][leaflet + "_lipids"] for n in want]
    assert got == expected, f"{leaflet}: report {got}, largest remainder {expected}"
# The file: residues per name and leaflet (the vesicle is centred on the origin).
found = {}
for ch in gemmi.read_structure(cif)[0]:
    for res in ch:
        c = gemmi.Position(0, 0, 0)
        for a in res:
            c += a.pos
        c /= len(res)
        p = res["P"][0].pos
        leaflet = "outer" if p.length() > c.length() else "inner"
        found[(res.name, leaflet)] = found.get((res.name, leaflet), 0) + 1
for n in want:
    for leaflet in ("outer", "inner"):
        a, b = found.get((n, leaflet), 0), species[n][leaflet + "_lipids"]
        assert a == b, f"{n} {leaflet}: file has {a}, report says {b}"
assert sum(found.values()) == report["molecules"], (found, report["molecules"])
print("ok: counts per species and leaflet:", {f"{k[0]}/{k[1]}": v for k, v in sorted(found.items())})
PY
    "$DECLASH" check "$T/m1.cif" --report "$T/c.json" >/dev/null || fail "declash check exited $?"
    expect_eq "check clash_pairs" "$(json_get c.json clash_pairs)" 0
    "$PYTHON" "$CHECKER" "$T/m1.cif" >ind.json || fail "independent checker exited $?"
    expect_eq "independent clash_pairs" "$(json_get ind.json clash_pairs)" 0
    expect_eq "independent atoms vs report" "$(json_get ind.json atoms)" "$(json_get m1.json atoms)"

    # Bad mixes: each refused with a message naming the problem, nothing written.
    expect_refused "mix: fractions do not sum to 1" "$T/o.cif" 'sum' \
        "$DECLASH" vesicle --lipid POPC:0.5,DOPC:0.3 "${SMALL[@]}" -o "$T/o.cif"
    expect_refused "mix: unknown lipid name" "$T/o.cif" 'XYZPC.*(known|file)' \
        "$DECLASH" vesicle --lipid POPC:0.5,XYZPC:0.5 "${SMALL[@]}" -o "$T/o.cif"
    expect_refused "mix: missing lipid file" "$T/o.cif" 'nope\.pdb.*no such' \
        "$DECLASH" vesicle --lipid POPC:0.5,/nope.pdb:0.5 "${SMALL[@]}" -o "$T/o.cif"
    expect_refused "mix: zero fraction" "$T/o.cif" 'positive' \
        "$DECLASH" vesicle --lipid POPC:1,DOPC:0 "${SMALL[@]}" -o "$T/o.cif"
    expect_refused "mix: a species without a fraction" "$T/o.cif" 'fraction' \
        "$DECLASH" vesicle --lipid POPC:0.5,DOPC "${SMALL[@]}" -o "$T/o.cif"
    expect_refused "mix: a species listed twice" "$T/o.cif" 'twice' \
        "$DECLASH" vesicle --lipid POPC:0.5,POPC:0.5 "${SMALL[@]}" -o "$T/o.cif"
    no_stray_files
}

# clashscore: 1000 * (pairs of atoms of different bodies with van der Waals overlap >= 0.4 Å) /
# atoms. (1) A constructed file with a known number of such pairs, isolated 30 Å apart: C-C
# pairs (Bondi 1.70 + 1.70) at overlaps 0.2, 0.35, 0.45, 0.6 and 1.0 Å, an H-H pair (1.20 + 1.20)
# at 0.5 Å and an N-O pair (1.55 + 1.52) at 0.3 Å, one pair inside one residue (never counted)
# and one between two residues of one chain (counted with --rigid residue, not with chain).
# (2) The shared data files and a crowded two-copy BPTI: equal to the independent checker's count.
case_clashscore() {
    need_checker
    "$PYTHON" - "$T/known.pdb" <<'PY'
import sys
rows = []  # (chain, resseq, resname, atom, element, x)
def pair(k, chain_a, res_a, chain_b, res_b, el_a, el_b, distance, name_b="BBB"):
    y = 30.0 * k
    rows.append((chain_a, res_a, "AAA", el_a + "1", el_a, 0.0, y))
    rows.append((chain_b, res_b, name_b, el_b + "2", el_b, distance, y))
pair(0, "A", 1, "B", 1, "C", "C", 3.4 - 0.2)
pair(1, "A", 2, "B", 2, "C", "C", 3.4 - 0.35)
pair(2, "A", 3, "B", 3, "C", "C", 3.4 - 0.45)   # serious
pair(3, "A", 4, "B", 4, "C", "C", 3.4 - 0.6)    # serious
pair(4, "A", 5, "B", 5, "C", "C", 3.4 - 1.0)    # serious, the worst
pair(5, "A", 6, "B", 6, "H", "H", 2.4 - 0.5)    # serious
pair(6, "A", 7, "B", 7, "N", "O", 3.07 - 0.3)
pair(7, "A", 8, "A", 8, "C", "C", 3.4 - 0.8, "AAA")  # one residue: never
pair(8, "A", 9, "A", 10, "C", "C", 3.4 - 0.7)   # one chain: residue bodies only
with open(sys.argv[1], "w") as f:
    for i, (ch, seq, name, atom, el, x, y) in enumerate(rows, 1):
        f.write(f"HETATM{i:5d} {atom:<4s} {name:3s} {ch}{seq:4d}    {x:8.3f}{y:8.3f}{0.0:8.3f}  1.00  0.00          {el:>2s}\n")
    f.write("END\n")
PY
    local unit expected
    for unit in residue chain; do
        [[ $unit == residue ]] && expected=5 || expected=4
        local rc
        run_rc rc "$DECLASH" check "$T/known.pdb" --rigid "$unit" --top 3 --json "$T/k.json" --overwrite
        [[ $rc -eq 0 || $rc -eq 1 ]] || fail "check known.pdb exited $rc: $(cat err.txt)"
        grep -q "^clashscore " out.txt || fail "no clashscore line in the text output: $(cat out.txt)"
        "$PYTHON" - "$T/k.json" "$expected" <<'PY' || fail "clashscore of known.pdb --rigid $unit"
import json, sys
cs, expected = json.load(open(sys.argv[1]))["clashscore"], int(sys.argv[2])
assert cs["serious_overlaps"] == expected, cs
assert cs["atoms"] == 18, cs
assert abs(cs["value"] - 1000.0 * expected / 18) < 1e-9, cs
worst = cs["worst_pairs"][0]
assert abs(worst["overlap"] - 1.0) < 2e-3 and abs(worst["distance"] - 2.4) < 2e-3, worst
assert (worst["a"]["chain"], worst["a"]["seq"], worst["a"]["residue"], worst["a"]["atom"]) == ("A", "5", "AAA", "C1"), worst
assert (worst["b"]["chain"], worst["b"]["residue"], worst["b"]["atom"]) == ("B", "BBB", "C2"), worst
assert len(cs["worst_pairs"]) == 3 and cs["worst_pairs"][1]["overlap"] >= cs["worst_pairs"][2]["overlap"]
PY
        "$PYTHON" "$CHECKER" "$T/known.pdb" --rigid "$unit" >ind.json || fail "checker exited $?"
        expect_eq "independent serious overlaps, known.pdb --rigid $unit" \
            "$(json_get ind.json serious_overlaps)" "$expected"
        echo "ok: known.pdb --rigid $unit: $expected serious overlaps, clashscore $(json_get ind.json clashscore)"
    done

    local files=()
    local f
    # ../shared's sample proteins join the files when present; under CI they must be there.
    [[ ${CI:-} != true || -r $HERE/../../../shared/data/openmm_bpti.pdb ]] ||
        fail "needed in CI, but absent: ../shared/data/openmm_bpti.pdb"
    for f in "$HERE/../../../shared/data/"*.pdb "$POPC"; do [[ -r $f ]] && files+=("$f"); done
    if [[ -r $HERE/../../../shared/data/openmm_bpti.pdb ]]; then
        # Two BPTI copies 6 Å apart in chains A and B: many serious overlaps between chains.
        "$PYTHON" - "$HERE/../../../shared/data/openmm_bpti.pdb" "$T/two_bpti.pdb" <<'PY'
import sys, gemmi
st = gemmi.read_structure(sys.argv[1])
st.setup_entities()
model = st[0]
copy = model[0].clone()
copy.name = "B"
for res in copy:
    for a in res:
        a.pos = gemmi.Position(a.pos.x + 6.0, a.pos.y, a.pos.z)
model.add_chain(copy)
st.write_pdb(sys.argv[2])
PY
        files+=("$T/two_bpti.pdb")
    fi
    [[ ${#files[@]} -gt 0 ]] || skip "no structure files to compare clashscores on"
    for f in "${files[@]}"; do
        for unit in residue chain; do
            run_rc rc "$DECLASH" check "$f" --rigid "$unit" --json "$T/c.json" --overwrite
            [[ $rc -eq 0 || $rc -eq 1 ]] || fail "check $f exited $rc: $(cat err.txt)"
            "$PYTHON" "$CHECKER" "$f" --rigid "$unit" >ind.json || fail "checker exited $? on $f"
            "$PYTHON" - "$T/c.json" ind.json <<'PY' || fail "clashscore of $f --rigid $unit differs"
import json, sys
ours, theirs = json.load(open(sys.argv[1]))["clashscore"], json.load(open(sys.argv[2]))
assert ours["serious_overlaps"] == theirs["serious_overlaps"], (ours["serious_overlaps"], theirs["serious_overlaps"])
assert abs(ours["value"] - theirs["clashscore"]) < 1e-9
PY
            echo "ok: $(basename "$f") --rigid $unit: clashscore $(json_get ind.json clashscore)" \
                "($(json_get ind.json serious_overlaps) serious overlaps)"
        done
    done
    if [[ -e $T/two_bpti.pdb ]]; then
        run_rc rc "$DECLASH" check "$T/two_bpti.pdb" --rigid chain --json "$T/c.json" --overwrite
        "$PYTHON" -c 'import json,sys; sys.exit(0 if json.load(open(sys.argv[1]))["clashscore"]["serious_overlaps"] > 0 else 1)' \
            "$T/c.json" || fail "two overlapping BPTI copies show no serious overlap between chains"
    fi
}

# reading_bad_input: what `declash check` and the molecule reader of `declash vesicle` do with
# files that are incomplete or odd: each reads with a note saying what was chosen, or is refused
# (exit 2) with a message naming the file, writing nothing.
case_reading_bad_input() {
    local rc
    # Two lipid-like residues without element columns (77-78), in two models.
    cat >"$T/noel.pdb" <<'EOF2'
MODEL        1
ATOM      1  P   LIP A   1       0.000   0.000  10.000  1.00  0.00
ATOM      2  C21 LIP A   1       0.000   0.000   5.000  1.00  0.00
ATOM      3  C31 LIP A   1       0.000   1.000   5.000  1.00  0.00
ATOM      4  P   LIP A   2      10.000   0.000  10.000  1.00  0.00
ATOM      5  C21 LIP A   2      10.000   0.000   5.000  1.00  0.00
ATOM      6  C31 LIP A   2      10.000   1.000   5.000  1.00  0.00
ENDMDL
MODEL        2
ATOM      1  P   LIP A   1       3.000   0.000  10.000  1.00  0.00
ENDMDL
END
EOF2
    run_rc rc "$DECLASH" check "$T/noel.pdb" --json "$T/c.json"
    expect_eq "check noel.pdb exit" "$rc" 0
    grep -qi 'without an element symbol.*inferred' err.txt || fail "check: no element note: $(cat err.txt)"
    grep -qi '2 models.*first' err.txt || fail "check: no models note: $(cat err.txt)"
    expect_eq "check noel.pdb atoms (first model)" "$(json_get c.json atoms)" 6
    "$PYTHON" -c 'import json,sys; n=json.load(open(sys.argv[1]))["notes"]; sys.exit(0 if any("inferred" in x for x in n) else 1)' \
        "$T/c.json" || fail "the JSON report does not carry the element note"
    run_rc rc "$DECLASH" vesicle --lipid "$T/noel.pdb" --lipids 200 --apl 200 --max-iterations 1 -q -o "$T/v.cif"
    [[ $rc -eq 0 || $rc -eq 1 ]] || fail "vesicle from noel.pdb exited $rc: $(cat err.txt)"
    grep -qi 'without an element symbol.*inferred' err.txt || fail "vesicle: no element note: $(cat err.txt)"
    grep -qi '2 models, using the first' err.txt || fail "vesicle: no models note: $(cat err.txt)"
    rm -f "$T/v.cif" "$T/c.json"

    # Cut inside a line: refused by both readers.
    head -c 120 "$T/noel.pdb" >"$T/cut.pdb" # inside the y coordinate of atom 2
    expect_refused "check: PDB cut inside a line" "" 'cut\.pdb.*too short' "$DECLASH" check "$T/cut.pdb"
    expect_eq "check on a cut PDB: exit" "$LAST_RC" 2
    expect_refused "vesicle: PDB cut inside a line" "$T/o.cif" 'cut\.pdb.*too short' \
        "$DECLASH" vesicle --lipid "$T/cut.pdb" "${SMALL[@]}" -o "$T/o.cif"
    # Cut at a line end: read, with a note that END is missing.
    head -n 4 "$T/noel.pdb" >"$T/cut2.pdb"
    run_rc rc "$DECLASH" check "$T/cut2.pdb"
    expect_eq "check on a PDB cut at a line end: exit" "$rc" 0
    grep -qi 'without an END record' err.txt || fail "no note on the missing END: $(cat err.txt)"
    # A gzip file cut short, and a gzip of nothing.
    gzip -c "$T/noel.pdb" >"$T/full.pdb.gz"
    head -c 60 "$T/full.pdb.gz" >"$T/cut.pdb.gz"
    expect_refused "check: truncated gzip" "" 'cut\.pdb\.gz.*truncated or damaged gzip' \
        "$DECLASH" check "$T/cut.pdb.gz"
    expect_eq "check on a truncated gzip: exit" "$LAST_RC" 2
    expect_refused "vesicle: truncated gzip" "$T/o.cif" 'truncated or damaged gzip' \
        "$DECLASH" vesicle --lipid "$T/cut.pdb.gz" "${SMALL[@]}" -o "$T/o.cif"
    printf '' | gzip -c >"$T/nothing.pdb.gz"
    expect_refused "check: gzip of nothing" "" 'empty once decompressed' "$DECLASH" check "$T/nothing.pdb.gz"
    : >"$T/empty.cif"
    expect_refused "vesicle: empty file" "$T/o.cif" 'empty\.cif.*empty' \
        "$DECLASH" vesicle --lipid "$T/empty.cif" "${SMALL[@]}" -o "$T/o.cif"
    no_stray_files
}

# vesicle_water: `declash vesicle --water` fills the lumen and a shell outside from OpenMM's
# TIP3P box in a cubic periodic box: exit 0, clash-free at 2 Å at the minimum image by the
# independent checker, no water oxygen between the lumen's and the shell's spheres (the report's
# radii; nor inside the lipids' own span: none in the hydrophobic core), the bulk of the lumen and
# of the outside within 3 % of the box's own density (computed here from tip3p.pdb), NaCl pairs
# = 0.15 x waters / 55.51 (the waters before the ions took their places), and 1 and 2 threads
# write the same bytes. Refused before any work: a one-molecule water file, --water-file without
# --water, a thickness under 3 Å, the GPU backend (no periodic boxes there).
case_vesicle_water() {
    need_popc
    need_checker
    local tip3p=/usr/lib/python3/dist-packages/openmm/app/data/tip3p.pdb n rc
    [[ -r $tip3p ]] || skip "OpenMM's tip3p.pdb is absent"
    for n in 1 2; do
        rc=0
        "$DECLASH" vesicle --lipids 700 --water 4 --seed 2 --threads "$n" -q -o "$T/w$n.cif" --report "$T/w$n.json" || rc=$?
        expect_eq "vesicle --water --threads $n exit" "$rc" 0
    done
    cmp "$T/w1.cif" "$T/w2.cif" || fail "vesicle --water: --threads 1 and --threads 2 outputs differ"
    "$PYTHON" "$CHECKER" "$T/w1.cif" --periodic --tolerance 2.0 > "$T/clash.json"
    expect_eq "pairs under 2 Å at the minimum image" "$(json_get "$T/clash.json" clash_pairs)" 0
    "$PYTHON" - "$T/w1.cif" "$T/w1.json" "$tip3p" <<'PY' || fail "vesicle water (see above)"
import json, sys
import gemmi, numpy as np
st, report = gemmi.read_structure(sys.argv[1]), json.load(open(sys.argv[2]))
w = report["water"]
box = [l for l in open(sys.argv[3]) if l.startswith("CRYST1")][0]
edges = [float(box[6:15]), float(box[15:24]), float(box[24:33])]
n_box = sum(1 for l in open(sys.argv[3]) if l.startswith(("ATOM", "HETATM")) and l[12:16].strip() == "O")
box_density = n_box * 18.015 * 1.66054 / (edges[0] * edges[1] * edges[2])
assert abs(st.cell.a - w["box"]) < 1e-3 and st.cell.a == st.cell.b == st.cell.c, (st.cell, w["box"])
oxygens, lipid, na, cl = [], [], 0, 0
for ch in st[0]:
    for res in ch:
        for a in res:
            p = [a.pos.x, a.pos.y, a.pos.z]
            if res.name == "HOH":
                if a.name == "O":
                    oxygens.append(p)
            elif res.name == "SOD":
                na += 1
            elif res.name == "CLA":
                cl += 1
            else:
                lipid.append(p)
L = st.cell.a
o = np.array(oxygens)
o -= L * np.round(o / L)  # the vesicle is centred on the origin
r = np.linalg.norm(o, axis=1)
rl = np.linalg.norm(np.array(lipid), axis=1)
assert len(o) == w["lumen_waters"] + w["outer_waters"], (len(o), w)
between = int(((r > w["lumen_radius"]) & (r < w["shell_radius"])).sum())
assert between == 0, f"{between} water oxygens between the lumen and the shell"
m = 18.015 * 1.66054
inner, outer = rl.min() - 2, rl.max() + 2
lumen = (r < inner).sum() * m / (4 / 3 * np.pi * inner ** 3)
outside = (r > outer).sum() * m / (L ** 3 - 4 / 3 * np.pi * outer ** 3)
print(f"box {box_density:.4f}, lumen {lumen:.4f} ({(r < inner).sum()} waters), outside {outside:.4f}")
assert (r < inner).sum() > 500, "too few lumen waters for a density"  # 700 lipids: a lumen of about 20 Å
assert abs(lumen / box_density - 1) < 0.03 and abs(outside / box_density - 1) < 0.03, (lumen, outside, box_density)
waters = len(o) + na + cl
assert na == cl == w["sodium"] == w["chloride"] == round(0.15 * waters / 55.51), (na, cl, waters)
PY
    head -1 "$tip3p" > "$T/one.pdb"
    grep -m3 '^ATOM' "$tip3p" >> "$T/one.pdb"
    local what args
    for what in "one-molecule water file" "water file without --water" "thin water" "gpu backend"; do
        case $what in
            one-*) args=(--water 5 --water-file "$T/one.pdb") ;;
            water\ file*) args=(--water-file "$tip3p") ;;
            thin*) args=(--water 1) ;;
            gpu*) args=(--water 5 --backend gpu) ;;
        esac
        rc=0
        "$DECLASH" vesicle --lipids 300 "${args[@]}" -q -o "$T/bad.cif" 2> "$T/err.txt" || rc=$?
        [[ $rc -eq 2 ]] || fail "$what: exit $rc, expected 2 ($(cat "$T/err.txt"))"
        [[ ! -e $T/bad.cif ]] || fail "$what: wrote a file"
    done
    grep -q "not an equilibrated water box" <("$DECLASH" vesicle --lipids 300 --water 5 --water-file "$T/one.pdb" -q -o "$T/bad.cif" 2>&1) ||
        fail "one-molecule water file: no message"
}

# vesicle_protein*: `declash vesicle --protein FILE[:COUNT]` with two copies of ../shared's BPTI
# (the one protein there; it stands in for a membrane protein). tests/cli/vesicle_protein_check.py
# checks each copy's placement independently (gemmi + numpy: the file superposed on the written
# copy, its z = 0 point on the mid-plane sphere, its z axis radial, no lipid near its axis where
# the vesicle without proteins has some, the lipid count the plan less the report's displaced).
# Clashes: the independent checker on the model without the proteins (residue bodies) and on the
# whole model with chain bodies (each copy is a chain of its own), as bilayer's protein case does.
need_bpti() {
    BPTI=$HERE/../../../shared/data/openmm_bpti.pdb
    [[ -r $BPTI ]] || skip "../shared/data/openmm_bpti.pdb is absent"
}

# vesicle_protein: a 1500-lipid vesicle (mid-plane radius 72.9 Å) with two copies: exit 0, 1 and
# 2 threads write the same bytes, the plan line names the proteins, the checks above; the
# footprint (no lipid near a copy's axis) on the same run stopped after one iteration, the lipids
# as built (during the solve one lipid settles 7.0 Å from an axis, where BPTI is narrow).
case_vesicle_protein() {
    need_popc
    need_checker
    need_bpti
    local n rc
    for n in 1 2; do
        rc=0
        "$DECLASH" vesicle --lipids 1500 --seed 2 --protein "$BPTI:2" --threads "$n" -o "$T/p$n.cif" --report "$T/p$n.json" \
            2> "$T/err$n.txt" || rc=$?
        expect_eq "vesicle --protein --threads $n exit" "$rc" 0
    done
    cmp "$T/p1.cif" "$T/p2.cif" || fail "vesicle --protein: --threads 1 and --threads 2 outputs differ"
    grep -q "proteins: 2 x .*openmm_bpti.pdb" "$T/err1.txt" || fail "the plan line does not name the proteins: $(head -n 3 "$T/err1.txt")"
    grep -q "copy 2: displaced [0-9]* lipids" "$T/err1.txt" || fail "no displaced lipids per copy on stderr"
    "$DECLASH" vesicle --lipids 1500 --seed 2 -q -o "$T/plain.cif"
    # The same run stopped after one iteration (exit 1: not at rest): the lipids as built.
    rc=0
    "$DECLASH" vesicle --lipids 1500 --seed 2 --protein "$BPTI:2" --max-iterations 1 -q -o "$T/start.cif" || rc=$?
    expect_eq "vesicle --protein --max-iterations 1 exit" "$rc" 1
    "$PYTHON" "$HERE/vesicle_protein_check.py" "$T/p1.cif" "$T/p1.json" "$BPTI" "$T/plain.cif" "$T/rest.cif" "$T/start.cif" ||
        fail "vesicle --protein placement (see above)"
    "$PYTHON" "$CHECKER" "$T/rest.cif" --tolerance 2.0 > "$T/c.json"
    expect_eq "pairs under 2 Å among the lipids" "$(json_get "$T/c.json" clash_pairs)" 0
    "$PYTHON" "$CHECKER" "$T/p1.cif" --tolerance 2.0 --rigid chain > "$T/c.json"
    expect_eq "pairs under 2 Å between the proteins' chains and the rest" "$(json_get "$T/c.json" clash_pairs)" 0
    expect_eq "chains: the lipids' and the two copies'" "$(json_get "$T/c.json" bodies)" 3
}

# vesicle_protein_water: the same with --water 3 around a 700-lipid vesicle (radius 52.5 Å):
# exit 0, the checks above (the water too: pairs at the minimum image), Cl- beyond the Na+ as
# many as the two BPTI copies' charge (counted here from its residue names), and OpenMM's PDBxFile
# reads the model with the proteins' bonds: as many as OpenMM's PDBFile gives BPTI (its peptide
# bonds, and the disulfides from its CONECT) per copy, plus two per water (the lipids have none
# without --bonds; vesicle_openmm checks those).
case_vesicle_protein_water() {
    need_popc
    need_checker
    need_bpti
    local rc=0
    "$DECLASH" vesicle --lipids 700 --water 3 --seed 2 --protein "$BPTI:2" -q -o "$T/w.cif" --report "$T/w.json" || rc=$?
    expect_eq "vesicle --protein --water exit" "$rc" 0
    "$DECLASH" vesicle --lipids 700 --seed 2 -q -o "$T/plain.cif"
    "$PYTHON" "$HERE/vesicle_protein_check.py" "$T/w.cif" "$T/w.json" "$BPTI" "$T/plain.cif" "$T/rest.cif" ||
        fail "vesicle --protein --water placement (see above)"
    "$PYTHON" "$CHECKER" "$T/rest.cif" --periodic --tolerance 2.0 > "$T/c.json"
    expect_eq "pairs under 2 Å among lipids, water and ions" "$(json_get "$T/c.json" clash_pairs)" 0
    "$PYTHON" "$CHECKER" "$T/w.cif" --periodic --tolerance 2.0 --rigid chain > "$T/c.json"
    expect_eq "pairs under 2 Å between the proteins' chains and the rest" "$(json_get "$T/c.json" clash_pairs)" 0
    # Neutral: the ions as written (gemmi) against the proteins' charge counted here from BPTI's
    # residue names (ASP, GLU -1; LYS, ARG +1), and the salt as pairs of the rest.
    "$PYTHON" - "$T/w.cif" "$BPTI" <<'PY' || fail "vesicle --protein --water: ions do not neutralise the proteins (see above)"
import sys, gemmi
model = gemmi.read_structure(sys.argv[1])[0]
names = [r.name for ch in model for r in ch]
na, cl = names.count("SOD"), names.count("CLA")
bpti = gemmi.read_structure(sys.argv[2])[0]
charge = sum({"ASP": -1, "GLU": -1, "LYS": 1, "ARG": 1}.get(r.name, 0) for ch in bpti for r in ch)
print(f"ions: {na} Na+, {cl} Cl-; BPTI {charge:+d} e per copy, 2 copies")
assert na + 2 * charge == cl, (na, cl, charge)
assert na > 0
PY
    "$PYTHON" -c 'import openmm' 2>/dev/null || skip "OpenMM (python3-openmm) is absent"
    "$PYTHON" - "$T/w.cif" "$BPTI" <<'PY' || fail "vesicle --protein --water in OpenMM (see above)"
import sys
from openmm import app
top = app.PDBxFile(sys.argv[1]).topology
per_copy = app.PDBFile(sys.argv[2]).topology.getNumBonds()
waters = sum(1 for r in top.residues() if r.name == "HOH")
chains = [c for c in top.chains() if next(c.residues()).name not in ("POP", "HOH", "SOD", "CLA")]
print(f"OpenMM: {top.getNumAtoms()} atoms, {top.getNumBonds()} bonds ({per_copy} per BPTI copy, {waters} waters), "
      f"protein chains of {[len(list(c.residues())) for c in chains]} residues")
assert [len(list(c.residues())) for c in chains] == [58, 58], chains
assert top.getNumBonds() == 2 * per_copy + 2 * waters, (top.getNumBonds(), per_copy, waters)
PY
}

# vesicle_openmm: with --bonds, a 300-lipid vesicle's mmCIF has each lipid's bonds (_struct_conn,
# from the conformers' covalent distances): OpenMM's PDBxFile reads atoms - 1 bonds per POPC (a tree) and
# ForceField('charmm36.xml').createSystem matches every lipid to its CHARMM36 template, which
# needs exactly the right bond graph (a missing or extra bond leaves a residue unmatched).
case_vesicle_openmm() {
    need_popc
    "$PYTHON" -c 'import openmm' 2>/dev/null || skip "OpenMM (python3-openmm) is absent"
    "$DECLASH" vesicle --lipids 300 --bonds -q -o "$T/v.cif" || fail "vesicle --lipids 300 --bonds failed"
    "$PYTHON" - "$T/v.cif" <<'PY' || fail "the vesicle's mmCIF in OpenMM (see above)"
import sys
from openmm import app
top = app.PDBxFile(sys.argv[1]).topology
lipids = [r for r in top.residues() if r.name == "POP"]
want = sum(len(list(r.atoms())) - 1 for r in lipids)
print(f"OpenMM: {top.getNumAtoms()} atoms, {len(lipids)} lipids, {top.getNumBonds()} bonds (want {want})")
assert len(lipids) == 300 and top.getNumBonds() == want, (len(lipids), top.getNumBonds(), want)
system = app.ForceField("charmm36.xml").createSystem(top, nonbondedMethod=app.NoCutoff, constraints=None)
assert system.getNumParticles() == top.getNumAtoms()
print("CHARMM36 createSystem: every lipid matched its template")
PY
}

# vesicle_protein_bad_input: refused before any work, exit 2, no file written, the message naming
# the problem: a missing, an empty, a malformed and an mmCIF protein file, @X,Y (a vesicle has no
# box coordinates), COUNT 0, an absurd COUNT, a protein too wide for the vesicle, more copies than
# fit side by side, the GPU backend.
case_vesicle_protein_bad_input() {
    need_popc
    need_bpti
    : > "$T/empty.pdb"
    printf 'ATOM      1  N   ARG A   1       x.481  11.293   0.204  1.00  0.00           N\n' > "$T/bad.pdb"
    cp "$BPTI" "$T/bpti.cif"
    local what args words
    for what in missing empty malformed mmcif position count0 absurd wide crowded gpu; do
        case $what in
            missing) args=(--lipids 1500 --protein "$T/none.pdb"); words='none\.pdb.*(no such|not found|exist)' ;;
            empty) args=(--lipids 1500 --protein "$T/empty.pdb"); words='empty\.pdb' ;;
            malformed) args=(--lipids 1500 --protein "$T/bad.pdb"); words='bad\.pdb' ;;
            mmcif) args=(--lipids 1500 --protein "$T/bpti.cif"); words='mmCIF proteins are not read' ;;
            position) args=(--lipids 1500 --protein "$BPTI@10,20"); words='@X,Y.*vesicle' ;;
            count0) args=(--lipids 1500 --protein "$BPTI:0"); words='count must be at least 1' ;;
            absurd) args=(--lipids 1500 --protein "$BPTI:123456789012"); words='count must be at most' ;;
            wide) args=(--lipids 300 --protein "$BPTI"); words='too wide for the vesicle' ;;
            crowded) args=(--lipids 1500 --protein "$BPTI:200"); words='copy [0-9]+ of 200 proteins in all does not fit' ;;
            gpu) args=(--lipids 1500 --protein "$BPTI" --backend gpu); words='backend' ;;
        esac
        expect_refused "vesicle --protein: $what" "$T/o.cif" "$words" "$DECLASH" vesicle "${args[@]}" -q -o "$T/o.cif"
        expect_eq "vesicle --protein: $what: exit" "$LAST_RC" 2
    done
}
