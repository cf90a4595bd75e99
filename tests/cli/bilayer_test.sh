#!/usr/bin/env bash
# End-to-end tests of `declash bilayer`, each output measured by tools other than declash:
# tools/independent_check.py --periodic (clashes at the minimum image) and tools/bilayer_check.py
# (leaflets, area per lipid, thickness, orientation, water, ions, protein contacts), both gemmi +
# numpy + scipy.
# Usage: bilayer_test.sh PATH/TO/declash CASE
#   CASE: plain | water | water_file | vdw | protein | asymmetric | box | counts | determinism | bad_input
# Exit 0 pass, 1 fail, 77 skipped (Debian's OpenMM lipid patches or the Python modules are absent).
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
TOOLS="$HERE/../../tools"
DATA=$(realpath -m "$HERE/../../../shared/data")
source "$HERE/../e2e_common.sh"
e2e_start "$@"

[[ -f /usr/lib/python3/dist-packages/openmm/app/data/POPC.pdb ]] || skip "Debian's python3-simtk (the POPC patch) is absent"
"$PYTHON" -c 'import gemmi, scipy.spatial, numpy' 2>/dev/null || skip "the checkers need python3-gemmi, python3-scipy and python3-numpy"

# field FILE.json KEY[.KEY...]: a value of a JSON file.
field() {
    "$PYTHON" -c 'import json, sys
v = json.load(open(sys.argv[1]))
for k in sys.argv[2].split("."):
    v = v[int(k)] if isinstance(v, list) else v[k]
print(json.dumps(v) if isinstance(v, (bool, type(None), list, dict)) else v)' "$1" "$2"
}

# clashes FILE TOLERANCE: clash pairs at the minimum image, counted by the independent checker.
clashes() {
    "$PYTHON" "$TOOLS/independent_check.py" "$1" --periodic --tolerance "$2" > "$T/clash.json"
    field "$T/clash.json" clash_pairs
}

# One tile of OpenMM's POPC patch at 65 Å² per lipid: 62.9493 x 66.0849 Å.
TILE=62.9493x66.0849

case $CASE in
plain)
    "$DECLASH" bilayer --size $TILE -o "$T/b.pdb" --report "$T/b.json" -q
    expect_eq "clashes" "$(clashes "$T/b.pdb" 1.8)" 0
    expect_iteration_log "$T/b.json"
    "$PYTHON" "$TOOLS/bilayer_check.py" "$T/b.pdb" > "$T/m.json"
    expect_eq "upper lipids" "$(field "$T/m.json" lipids_upper)" 64
    expect_eq "lower lipids" "$(field "$T/m.json" lipids_lower)" 64
    expect_py "area per lipid within 2 % of 65" 'all(abs(float(x) - 65) < 1.3 for x in a)' \
        "$(field "$T/m.json" area_per_lipid.0)" "$(field "$T/m.json" area_per_lipid.1)"
    # OpenMM's equilibrated patch has P-P 36.6 Å; POPC measured 37-39 Å (Kucerka 2011).
    expect_py "P-P thickness" '33 < float(a[0]) < 42' "$(field "$T/m.json" thickness_pp)"
    expect_py "lipid axes near the normal" 'float(a[0]) > 0.85 and float(a[1]) > 0.85 and float(a[2]) > 0.3' \
        "$(field "$T/m.json" cos_median.0)" "$(field "$T/m.json" cos_median.1)" "$(field "$T/m.json" cos_min.0)"
    # The report agrees with the independent measures.
    expect_py "report thickness" 'abs(float(a[0]) - float(a[1])) < 0.01' \
        "$(field "$T/b.json" bilayer.thickness_pp)" "$(field "$T/m.json" thickness_pp)"
    grep -q '^CRYST1   62.949   66.085' "$T/b.pdb" || fail "no CRYST1 with the box"
    # The report gives the patch's own axis spread beside the model's (issue 22 item 4): the
    # independent measure of OpenMM's POPC.pdb itself agrees.
    "$PYTHON" "$TOOLS/bilayer_check.py" /usr/lib/python3/dist-packages/openmm/app/data/POPC.pdb > "$T/patch.json"
    expect_py "the patch's axis cosines as reported" 'abs(float(a[0]) - float(a[2])) < 0.005 and abs(float(a[1]) - float(a[3])) < 1e-4' \
        "$(field "$T/b.json" bilayer.orientation_cos_patch.upper.median)" "$(field "$T/b.json" bilayer.orientation_cos_patch.upper.min)" \
        "$(field "$T/patch.json" cos_median.0)" "$(field "$T/patch.json" cos_min.0)"
    expect_py "CONECT for every lipid bond" 'int(a[0]) >= 128 * 130 / 4' "$(grep -c '^CONECT' "$T/b.pdb")"
    ;;
water)
    "$DECLASH" bilayer --size $TILE --water 20 --salt 0.15 -o "$T/b.pdb" --report "$T/b.json" -q
    expect_eq "clashes" "$(clashes "$T/b.pdb" 1.8)" 0
    from=$(field "$T/b.json" bilayer.water_from)
    "$PYTHON" "$TOOLS/bilayer_check.py" "$T/b.pdb" --water-from "$from" > "$T/m.json"
    expect_eq "water in the core" "$(field "$T/m.json" water_atoms_in_core)" 0
    waters=$(field "$T/m.json" waters)
    expect_eq "waters as reported" "$waters" "$(field "$T/b.json" bilayer.waters)"
    # 0.15 mol/L: pairs = 0.15 * waters / 55.51 (rounded), POPC is neutral.
    expect_py "NaCl pairs" 'abs(int(a[0]) - round(0.15 * int(a[2]) / 55.51)) <= 1 and a[0] == a[1]' \
        "$(field "$T/m.json" sodium)" "$(field "$T/m.json" chloride)" "$waters"
    # The bulk water beyond the head groups has the tiled box's density (OpenMM's tip3p.pdb:
    # 0.992 g/cm3), within 3 % on each side (the count model before it left 0.88-0.91). Each
    # 2 Å slab of this 63 x 66 Å box holds about 280 waters from 4-6 independent tiles, so a
    # slab may stray by several per cent; none may by more than 12 % (a wall or a seam would).
    expect_py "bulk water 0.96-1.02 g/cm3 on each side" 'all(0.96 <= float(x) <= 1.02 for x in a)' \
        "$(field "$T/m.json" bulk_density.0)" "$(field "$T/m.json" bulk_density.1)"
    expect_py "every 2 Å bulk slab within 12 % of 1 g/cm3" 'all(abs(x - 1) < 0.12 for side in __import__("json").loads(a[0]) for x in side) and all(len(side) >= 3 for side in __import__("json").loads(a[0]))' \
        "$("$PYTHON" -c 'import json, sys; print(json.dumps(json.load(open(sys.argv[1]))["bulk_slab_density"]))' "$T/m.json")"
    expect_py "report's bulk density as measured" 'abs(float(a[0]) - float(a[2])) < 0.01 and abs(float(a[1]) - float(a[3])) < 0.01' \
        "$(field "$T/b.json" bilayer.bulk_water_density.upper)" "$(field "$T/b.json" bilayer.bulk_water_density.lower)" \
        "$(field "$T/m.json" bulk_density.0)" "$(field "$T/m.json" bulk_density.1)"
    ;;
water_file)
    # --water-file: an equilibrated box (OpenMM's SPC/E box, a CRYST1 and 895 waters) is tiled, so
    # the bulk has that box's density (computed here from the file); one molecule is counted into
    # the slab instead (1.0 g/cm3 less the solute volume at 1.35, the model before the tiling).
    SPCE=/usr/lib/python3/dist-packages/openmm/app/data/spce.pdb
    [[ -f $SPCE ]] || skip "OpenMM's spce.pdb is absent"
    "$DECLASH" bilayer --size $TILE --water 20 --water-file "$SPCE" -o "$T/b.pdb" --report "$T/b.json" -q
    expect_eq "clashes (SPC/E box)" "$(clashes "$T/b.pdb" 1.8)" 0
    "$PYTHON" "$TOOLS/bilayer_check.py" "$T/b.pdb" > "$T/m.json"
    box_density=$("$PYTHON" -c 'import sys
lines = open(sys.argv[1]).read().splitlines()
cell = [float(lines[0][6:15]), float(lines[0][15:24]), float(lines[0][24:33])]
n = sum(1 for l in lines if l.startswith(("ATOM", "HETATM")) and l[12:16].strip() == "O")
print(n * 18.015 * 1.66054 / (cell[0] * cell[1] * cell[2]))' "$SPCE")
    expect_py "bulk within 3 % of the SPC/E box's density" 'all(abs(float(x) / float(a[2]) - 1) < 0.03 for x in a[:2])' \
        "$(field "$T/m.json" bulk_density.0)" "$(field "$T/m.json" bulk_density.1)" "$box_density"
    grep -q "tiled over" "$T/b.json" || fail "the SPC/E box was not tiled (no note)"
    head -1 "$SPCE" > "$T/one.pdb"
    grep -m3 '^ATOM' "$SPCE" >> "$T/one.pdb"
    "$DECLASH" bilayer --size $TILE --water 20 --water-file "$T/one.pdb" -o "$T/c.pdb" --report "$T/c.json" -q
    expect_eq "clashes (one molecule)" "$(clashes "$T/c.pdb" 1.8)" 0
    grep -q "less the volume of the lipid and protein atoms" "$T/c.json" || fail "one water molecule was not counted into the slab (no note)"
    ;;
vdw)
    # --radii vdw: a pair keeps max(r1 + r2, tolerance), hydrogens at --hydrogen-radius, other
    # atoms at the scale times their van der Waals radius (gemmi's Bondi radii in the checker).
    "$DECLASH" bilayer --size $TILE --water 10 --radii vdw --threads 1 -o "$T/a.pdb" --report "$T/b.json" -q
    expect_eq "report radii" "$(field "$T/b.json" bilayer.radii)" vdw
    expect_py "the defaults" 'float(a[0]) == 0.85 and float(a[1]) == 0.7' \
        "$(field "$T/b.json" bilayer.radius_scale)" "$(field "$T/b.json" bilayer.hydrogen_radius)"
    "$PYTHON" "$TOOLS/independent_check.py" "$T/a.pdb" --periodic --radii vdw --radius-scale 0.85 \
        --tolerance 0 --hydrogen-radius 0.7 --floor 1.8 > "$T/clash.json"
    expect_eq "pairs under the vdw rule" "$(field "$T/clash.json" clash_pairs)" 0
    # The rule is stricter than the uniform one: the water oxygens stand at least 2 x 0.85 x 1.52 Å apart.
    expect_py "closest pair of water oxygens" 'float(a[0]) >= 2.583' "$("$PYTHON" -c 'import sys, gemmi, numpy as np
from scipy.spatial import cKDTree
st = gemmi.read_structure(sys.argv[1])
o = np.array([[a.pos.x, a.pos.y, a.pos.z] for ch in st[0] for r in ch if r.name == "HOH" for a in r if a.name == "O"])
box = np.array([st.cell.a, st.cell.b, st.cell.c]); w = np.mod(o, box); w[w >= box] = 0
print(cKDTree(w, boxsize=box).query(w, k=2)[0][:, 1].min())' "$T/a.pdb")"
    "$DECLASH" bilayer --size $TILE --water 10 --radii vdw --threads 2 -o "$T/c.pdb" -q
    cmp "$T/a.pdb" "$T/c.pdb" || fail "--radii vdw: 1 and 2 threads wrote different files"
    ;;
protein)
    [[ -f $DATA/openmm_bpti.pdb ]] || skip "../shared/data/openmm_bpti.pdb is absent"
    "$DECLASH" bilayer --size 125.8986x132.1698 --protein "$DATA/openmm_bpti.pdb" --water 15 \
        -o "$T/b.pdb" --report "$T/b.json" -q
    # The protein's own residues touch each other: count clashes among the other molecules, and
    # their contacts with the protein separately.
    "$PYTHON" "$TOOLS/bilayer_check.py" "$T/b.pdb" --without-protein "$T/rest.pdb" > "$T/m.json"
    expect_eq "clashes without the protein" "$(clashes "$T/rest.pdb" 1.8)" 0
    expect_eq "protein atoms" "$(field "$T/m.json" protein_atoms)" 892
    expect_eq "lipid atoms within 1.8 Å of the protein" "$(field "$T/m.json" lipid_atoms_near_protein)" 0
    expect_eq "water and ion atoms within 1.8 Å of the protein" "$(field "$T/m.json" solvent_atoms_near_protein)" 0
    displaced=$(field "$T/b.json" bilayer.proteins.0.lipids_displaced)
    expect_py "lipids displaced" 'int(a[0]) > 0 and int(a[1]) + int(a[2]) + int(a[0]) == 512' "$displaced" \
        "$(field "$T/m.json" lipids_upper)" "$(field "$T/m.json" lipids_lower)"
    # BPTI's net charge at pH 7 is +6 (ARG x6, LYS x4, ASP x2, GLU x2): six more Cl- than Na+.
    expect_py "counter-ions" 'int(a[1]) - int(a[0]) == 6' "$(field "$T/m.json" sodium)" "$(field "$T/m.json" chloride)"
    ;;
asymmetric)
    "$DECLASH" bilayer --size $TILE --upper POPC --lower POPE -o "$T/b.pdb" --report "$T/b.json" -q
    expect_eq "clashes" "$(clashes "$T/b.pdb" 1.8)" 0
    expect_eq "upper species" "$(field "$T/b.json" bilayer.species.upper)" '{"POPC": 64}'
    expect_eq "lower species" "$(field "$T/b.json" bilayer.species.lower)" '{"POPE": 64}'
    "$PYTHON" "$TOOLS/bilayer_check.py" "$T/b.pdb" > "$T/m.json"
    expect_py "area per lipid within 2 % of 65" 'all(abs(float(x) - 65) < 1.3 for x in a)' \
        "$(field "$T/m.json" area_per_lipid.0)" "$(field "$T/m.json" area_per_lipid.1)"
    ;;
box)
    # The box asked for (issue 22 item 2): 200 x 200 Å is not whole tiles (3.18 x 3.03); with
    # --box asked the leaflets are cut from the tiling, with room at the seams (at most 1.9 %
    # fewer lipids than the area's count). Checked independently (gemmi): the cell within 1 % of the request, the
    # area per lipid within 2 % of 65, no pair under 1.8 Å at the minimum image, the bulk
    # water's density, the axes; 1 and 2 threads the same file.
    "$DECLASH" bilayer --size 200x200 --water 20 --box asked --threads 1 -o "$T/b.pdb" --report "$T/b.json" -q
    expect_eq "clashes" "$(clashes "$T/b.pdb" 1.8)" 0
    "$PYTHON" "$TOOLS/bilayer_check.py" "$T/b.pdb" --water-from "$(field "$T/b.json" bilayer.water_from)" > "$T/m.json"
    cell=$("$PYTHON" -c 'import gemmi, sys; c = gemmi.read_structure(sys.argv[1]).cell; print(c.a, c.b)' "$T/b.pdb")
    expect_py "cell within 1 % of 200 x 200 Å" 'abs(float(a[0]) / 200 - 1) < 0.01 and abs(float(a[1]) / 200 - 1) < 0.01' $cell
    expect_py "lipids per leaflet: the area's count, at most 2 % fewer" 'int(a[0]) == int(a[1]) and float(a[2]) * float(a[3]) / (65 * 1.02) <= int(a[0]) <= round(float(a[2]) * float(a[3]) / 65)' \
        "$(field "$T/m.json" lipids_upper)" "$(field "$T/m.json" lipids_lower)" $cell
    expect_eq "report: lipids as counted" "$(field "$T/b.json" bilayer.lipids.upper)" "$(field "$T/m.json" lipids_upper)"
    expect_py "area per lipid within 2 % of 65" 'all(abs(float(x) / 65 - 1) < 0.02 for x in a)' \
        "$(field "$T/m.json" area_per_lipid.0)" "$(field "$T/m.json" area_per_lipid.1)"
    expect_eq "water in the core" "$(field "$T/m.json" water_atoms_in_core)" 0
    expect_py "bulk water 0.96-1.02 g/cm3 on each side" 'all(0.96 <= float(x) <= 1.02 for x in a)' \
        "$(field "$T/m.json" bulk_density.0)" "$(field "$T/m.json" bulk_density.1)"
    expect_py "lipid axes near the normal" 'float(a[0]) > 0.9 and float(a[1]) > 0.9' \
        "$(field "$T/m.json" cos_median.0)" "$(field "$T/m.json" cos_median.1)"
    expect_eq "report: box asked" "$(field "$T/b.json" bilayer.box_asked)" "[200.0, 200.0]"
    expect_eq "report: tiling" "$(field "$T/b.json" bilayer.tiling)" cut
    "$DECLASH" bilayer --size 200x200 --water 20 --box asked --threads 2 -o "$T/c.pdb" -q
    cmp "$T/b.pdb" "$T/c.pdb" || fail "1 and 2 threads wrote different files"
    ;;
counts)
    # --lipids-upper / --lipids-lower: exact counts in a square box cut from the tiling, made
    # larger than their mean x --apl for room at the seams (each leaflet within 2 % of --apl).
    "$DECLASH" bilayer --lipids-upper 1300 --lipids-lower 1290 -o "$T/b.pdb" --report "$T/b.json" -q
    expect_eq "clashes" "$(clashes "$T/b.pdb" 1.8)" 0
    "$PYTHON" "$TOOLS/bilayer_check.py" "$T/b.pdb" > "$T/m.json"
    expect_eq "upper lipids" "$(field "$T/m.json" lipids_upper)" 1300
    expect_eq "lower lipids" "$(field "$T/m.json" lipids_lower)" 1290
    expect_py "area per lipid within 2 % of 65" 'all(abs(float(x) / 65 - 1) < 0.02 for x in a)' \
        "$(field "$T/m.json" area_per_lipid.0)" "$(field "$T/m.json" area_per_lipid.1)"
    expect_py "a square box" 'a[0] == a[1]' "$(field "$T/b.json" bilayer.box.0)" "$(field "$T/b.json" bilayer.box.1)"
    expect_eq "report: no box asked" "$(field "$T/b.json" bilayer.box_asked)" null
    ;;
determinism)
    "$DECLASH" bilayer --size $TILE --water 10 --threads 1 -o "$T/a.pdb" -q
    "$DECLASH" bilayer --size $TILE --water 10 --threads 2 -o "$T/b.pdb" -q
    cmp "$T/a.pdb" "$T/b.pdb" || fail "1 and 2 threads wrote different files"
    "$DECLASH" bilayer --size $TILE --water 10 --seed 2 -o "$T/c.pdb" -q
    ! cmp -s "$T/a.pdb" "$T/c.pdb" || fail "another seed wrote the same file"
    ;;
bad_input)
    expect_fail() { # expect_fail WHAT ARGS...: exit 2, a message, nothing written
        local what=$1
        shift
        set +e
        "$DECLASH" bilayer "$@" -o "$T/x.pdb" 2> "$T/err"
        local rc=$?
        set -e
        [[ $rc -eq 2 ]] || fail "$what: exit $rc, expected 2"
        grep -qi "error" "$T/err" || fail "$what: no message"
        [[ ! -e $T/x.pdb && ! -e $T/x.pdb_FORCED ]] || fail "$what: wrote a file"
    }
    expect_fail "no size" --water 10
    expect_fail "bad size" --size 10xz
    expect_fail "tiny box" --size 3
    expect_fail "bad apl" --size 60 --apl 0
    expect_fail "NaN water" --size 60 --water nan
    expect_fail "missing protein" --size 60 --protein "$T/none.pdb"
    expect_fail "unknown lipid" --size 60 --lipid XYZC
    expect_fail "both mixes" --size 60 --lipid POPC --upper POPC
    expect_fail "bad protein position" --size 60 --protein "x.pdb@1,a"
    expect_fail "size and lipids" --size 100 --lipids 300
    expect_fail "size and per-leaflet counts" --size 100 --lipids-upper 150 --lipids-lower 150
    expect_fail "lipids and per-leaflet counts" --lipids 300 --lipids-upper 150 --lipids-lower 150
    expect_fail "upper count alone" --lipids-upper 150
    expect_fail "one lipid" --lipids 1
    expect_fail "counts too far apart for one box" --lipids-upper 1000 --lipids-lower 1100
    grep -q "cannot share one box" "$T/err" || fail "counts too far apart: $(cat "$T/err")"
    expect_fail "bad --box" --size 100 --box round
    # A box too small for its seams is refused with --box asked (--box tiles rounds it), and so
    # are exact counts that would need one (64 + 64 lipids: about 65 Å), not rounded.
    expect_fail "--box asked too small to cut" --size 100 --box asked
    grep -q "cannot be cut from the tiling" "$T/err" || fail "--box asked too small: $(cat "$T/err")"
    expect_fail "exact counts in a box too small to cut" --lipids-upper 64 --lipids-lower 64
    grep -q "exact counts need the box cut" "$T/err" || fail "counts too small to cut: $(cat "$T/err")"
    # A water box whose first water lacks an atom (SPC/E box less its atom 3). OpenMM's spce.pdb
    # comes with its POPC.pdb (python3-simtk), which this script already needs.
    SPCE=/usr/lib/python3/dist-packages/openmm/app/data/spce.pdb
    [[ -f $SPCE ]] || skip "OpenMM's spce.pdb is absent"
    grep -v '^ATOM      3 ' "$SPCE" > "$T/broken.pdb"
    expect_fail "broken water box" --size 60 --water 10 --water-file "$T/broken.pdb"
    grep -q "not a water molecule" "$T/err" || fail "broken water box: $(cat "$T/err")"
    # (line 1 is the CRYST1: two whole waters, then the third one's hydrogens alone)
    sed -n '1,7p;9,10p' "$SPCE" > "$T/mixed.pdb"
    expect_fail "water box with a broken second residue" --size 60 --water 10 --water-file "$T/mixed.pdb"
    grep -q "is not a water like the first one" "$T/err" || fail "mixed water box: $(cat "$T/err")"
    # (Refused by the option parser, whose messages name the option: exit 2, nothing written.)
    for bad in "--radii atom" "--radius-scale -1"; do
        set +e
        "$DECLASH" bilayer --size 60 --radii vdw $bad -o "$T/x.pdb" 2> "$T/err"
        rc=$?
        set -e
        [[ $rc -eq 2 && ! -e $T/x.pdb ]] && grep -q -- "${bad% *}" "$T/err" || fail "$bad: exit $rc, not refused"
    done
    expect_fail "NaN radius scale" --size 60 --radii vdw --radius-scale nan
    expect_fail "negative hydrogen radius" --size 60 --radii vdw --hydrogen-radius -0.1
    expect_fail "NaN hydrogen radius" --size 60 --radii vdw --hydrogen-radius nan
    # The report naming the output's file by another spelling (./x.pdb: relative paths compared whole).
    expect_fail "report is the output" --size 60 --report "$(dirname "$T")/$(basename "$T")/./x.pdb"
    (cd "$T" && set +e; "$DECLASH" bilayer --size 60 -o x.pdb --report ./x.pdb 2> err; echo "rc=$?" >> err)
    grep -q "x.pdb is named for two outputs" "$T/err" && grep -q "rc=2" "$T/err" && [[ ! -e $T/x.pdb ]] \
        || fail "-o x.pdb --report ./x.pdb: not refused as one file: $(cat "$T/err")"
    touch "$T/x.pdb"
    set +e
    "$DECLASH" bilayer --size $TILE -o "$T/x.pdb" -q 2> "$T/err"
    rc=$?
    set -e
    [[ $rc -eq 2 && ! -s $T/x.pdb ]] || fail "an existing output was overwritten without --overwrite (exit $rc)"
    ;;
*)
    echo "unknown case $CASE" >&2
    exit 2
    ;;
esac
echo "PASS [$CASE]"
