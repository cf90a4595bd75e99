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
