#!/usr/bin/env bash
# End-to-end tests of declash-view in its headless mode, under xvfb-run with Mesa's llvmpipe.
# Usage: view_test.sh PATH/TO/declash-view PATH/TO/declash CASE
#   CASE: frames_show_state | preset_matches_cli | interactive_closes_cleanly | interactive_keys |
#         bad_input
# Exit 0 pass, 1 fail, 77 skipped (xvfb-run, python3 or the POPC file is absent).
# Frame rates are never asserted (software rendering is slow). Each case runs in a fresh
# temporary directory that is removed on exit.
set -euo pipefail

HERE=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
PNG_STATS="$HERE/png_stats.py"
CHECKER="$HERE/../../tools/independent_check.py"
BACKGROUND=12141c # the viewer's background colour (Palette::background)
# The smallest POPC vesicle the builder makes (224 lipids, ~30k atoms) resolves in about 30 steps.
SMALL=(--lipids 224)
# e2e_start, fail, skip, json_get, expect_eq, expect_py; PYTHON, POPC, SKIP.
source "$HERE/../e2e_common.sh"
E2E_PROGRAMS=2 E2E_USAGE="PATH/TO/declash-view PATH/TO/declash" e2e_start "$@"
VIEW=${PROGRAMS[0]}
cd "$T"
need_display() {
    command -v xvfb-run >/dev/null || skip "xvfb-run is absent (Debian package xvfb)"
}
need_popc() { [[ -r $POPC ]] || skip "lipid file $POPC is absent (Debian package python3-simtk)"; }
need_python() { [[ -x $PYTHON ]] || skip "$PYTHON is absent"; }

# view ARGS...: declash-view on a 24-bit virtual screen, software rendering.
view() {
    LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x1024x24" "$VIEW" "$@"
}

stats() { "$PYTHON" "$PNG_STATS" "$1" "$BACKGROUND" >"$1.json" || fail "cannot decode $1"; }

# frames_show_state: the first frame of a fresh vesicle shows colliding (red) molecules; the frame
# after the solver rests shows none and is green; both PNGs have the size asked for and are
# pictures (many colours, neither all background nor empty of it). The panels render too.
case_frames_show_state() {
    need_display
    need_popc
    need_python
    view "${SMALL[@]}" --seed 3 --until-rest --width 640 --height 480 --no-ui \
        --screenshot-first first.png --screenshot last.png 2>err.txt ||
        fail "declash-view exited $?: $(cat err.txt)"
    grep -q "at rest" err.txt || fail "the viewer did not report rest: $(cat err.txt)"
    stats first.png
    stats last.png
    for f in first last; do
        expect_eq "$f.png width" "$(json_get $f.png.json width)" 640
        expect_eq "$f.png height" "$(json_get $f.png.json height)" 480
        expect_py "$f.png has many colours" 'int(a[0]) >= 64' "$(json_get $f.png.json colours)"
        expect_py "$f.png is neither blank nor all molecule" '0.05 < float(a[0]) < 0.95' \
            "$(json_get $f.png.json background_fraction)"
    done
    expect_py "first frame shows colliding molecules (red pixels)" 'int(a[0]) >= 1000' \
        "$(json_get first.png.json red)"
    expect_eq "red pixels after rest" "$(json_get last.png.json red)" 0
    expect_py "frame after rest is green" 'int(a[0]) >= 1000' "$(json_get last.png.json green)"

    # With the panels (the default) at the default screenshot size of the README.
    view "${SMALL[@]}" --frames 2 --width 1024 --height 768 --screenshot ui.png 2>err.txt ||
        fail "declash-view with panels exited $?: $(cat err.txt)"
    stats ui.png
    expect_eq "ui.png width" "$(json_get ui.png.json width)" 1024
    expect_eq "ui.png height" "$(json_get ui.png.json height)" 768
    expect_py "ui.png has many colours" 'int(a[0]) >= 64' "$(json_get ui.png.json colours)"
    echo "ok: first $(cat first.png.json); last $(cat last.png.json); panels $(cat ui.png.json)"
}

# preset_matches_cli: a preset (with non-default values) loaded by the viewer and saved back by
# it gives, in `declash vesicle --preset`, the file the viewer exports after rest, byte for byte;
# another seed gives another file (so the comparison can fail).
case_preset_matches_cli() {
    need_display
    need_popc
    need_python
    "$PYTHON" - <<'PY'
import json
p = {"format": "declash-preset", "version": 1, "leeway_position": 3.5, "leeway_angle": 30.0,
     "seed": 4}
json.dump(p, open("custom.json", "w"))
PY
    # The viewer's solver on 1 thread, the CLI's on 2: the result must not depend on it.
    view --preset custom.json "${SMALL[@]}" --threads 1 --until-rest --no-ui --width 320 \
        --height 240 --save-preset saved.json --export view.cif 2>err.txt ||
        fail "declash-view exited $?: $(cat err.txt)"
    expect_eq "saved preset leeway_position" "$(json_get saved.json leeway_position)" 3.5
    expect_eq "saved preset seed" "$(json_get saved.json seed)" 4
    "$DECLASH" vesicle --preset saved.json --threads 2 "${SMALL[@]}" -o cli.cif -q ||
        fail "declash vesicle --preset saved.json exited $?"
    cmp view.cif cli.cif || fail "the viewer's export differs from declash vesicle with its preset"
    "$DECLASH" vesicle --preset saved.json --seed 5 "${SMALL[@]}" -o other.cif -q ||
        fail "declash vesicle --seed 5 exited $?"
    if cmp -s view.cif other.cif; then fail "another seed gave the same file"; fi
    if "$PYTHON" -c 'import gemmi, scipy.spatial, numpy' 2>/dev/null; then
        "$PYTHON" "$CHECKER" view.cif >ind.json || fail "independent checker exited $?"
        expect_eq "independent clash_pairs of the export" "$(json_get ind.json clash_pairs)" 0
    fi
    # A run that hits its iteration cap before rest: --until-rest exits 1 and says so.
    echo '{"format": "declash-preset", "version": 1, "max_iterations": 2}' >capped.json
    local rc=0
    view --preset capped.json "${SMALL[@]}" --until-rest --no-ui --width 320 --height 240 \
        --export capped.cif 2>err.txt || rc=$?
    expect_eq "exit code at the iteration cap" "$rc" 1
    grep -q "iteration cap reached" err.txt || fail "no cap message: $(cat err.txt)"
    grep -q "solver 2 iterations" err.txt || fail "not 2 iterations: $(cat err.txt)"
    echo "ok: viewer export == declash vesicle --preset saved.json ($(grep -cE '^(ATOM|HETATM) ' view.cif) atoms)"
}

# interactive_closes_cleanly: the window mode runs on a (virtual) display with the solver going,
# and SIGTERM mid-run closes it like the close box: exit 0, frames drawn, solver stopped. A
# headless run interrupted that way exits 2 and leaves no file behind.
case_interactive_closes_cleanly() {
    need_display
    need_popc
    # The viewer runs for 8 s; then SIGTERM to its own pid.
    LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x1024x24" bash -c \
        '"$1" --atoms 100000 --width 800 --height 600 2>err.txt & pid=$!; sleep 8; kill -TERM $pid; wait $pid' \
        _ "$VIEW" || fail "declash-view exited $? after SIGTERM: $(cat err.txt)"
    grep -q "closed after" err.txt || fail "no closing report: $(cat err.txt)"
    expect_py "frames drawn before the close" 'int(a[0]) >= 1' \
        "$(sed -n 's/.*closed after \([0-9]*\) frames.*/\1/p' err.txt)"
    ! grep -qi "error" err.txt || fail "errors in the log: $(cat err.txt)"
    echo "ok: $(grep 'closed after' err.txt)"
    # A headless run interrupted the same way publishes nothing and says so (exit 2). It is asked
    # for far more frames than software rendering draws in 3 s (a run until rest may finish
    # first on a fast machine).
    local rc=0
    LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x1024x24" bash -c \
        '"$1" --atoms 100000 --frames 1000000 --screenshot cut.png --export cut.cif 2>err.txt & pid=$!; sleep 3; kill -TERM $pid; wait $pid' \
        _ "$VIEW" || rc=$?
    expect_eq "exit code of an interrupted headless run" "$rc" 2
    grep -q "interrupted" err.txt || fail "no message about the interruption: $(cat err.txt)"
    [[ ! -e cut.png && ! -e cut.cif ]] || fail "an interrupted run left outputs"
    [[ -z $(find . -maxdepth 1 -name '.*' ! -name .) ]] || fail "temporary files left: $(ls -a)"
}

# interactive_keys: the window mode under its keyboard shortcuts and mouse (sent with
# tests/view/x11_send_keys, path in $X11_SEND_KEYS): P writes a screenshot of the window's size;
# paused, F5 rebuilds the scene in the background without running it; Space resumes and the
# solver rests after as many iterations as `declash vesicle` needs for the same vesicle; a left
# drag orbits the camera and R resets the view exactly.
case_interactive_keys() {
    need_display
    need_popc
    need_python
    [[ -x ${X11_SEND_KEYS:-} ]] || skip "the x11_send_keys helper was not built (libx11-dev)"
    LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x1024x24" \
        bash "$HERE/view_test.sh" "$VIEW" "$DECLASH" interactive_keys_on_display
}

# The part of interactive_keys that runs on the virtual display.
case_interactive_keys_on_display() {
    "$VIEW" "${SMALL[@]}" --paused --width 640 --height 480 2>err.txt &
    local pid=$! i
    # wait_for TEXT: polls the viewer's log (up to 2 minutes).
    wait_for() {
        for ((i = 0; i < 240; ++i)); do
            grep -q "$1" err.txt && return 0
            kill -0 "$pid" 2>/dev/null || break
            sleep 0.5
        done
        kill -TERM "$pid" 2>/dev/null || true
        fail "no '$1' in the viewer's log: $(cat err.txt)"
    }
    keys() { "$X11_SEND_KEYS" declash-view "$@" || fail "x11_send_keys $* exited $?"; }
    # press_until KEY TEXT: presses KEY until TEXT appears once more in the log (a key that
    # arrives while the viewer is still starting up can go unseen).
    press_until() {
        local try seen
        seen=$(grep -c "$2" err.txt || true)
        for ((try = 0; try < 12; ++try)); do
            keys "$1"
            for ((i = 0; i < 10; ++i)); do
                (($(grep -c "$2" err.txt || true) > seen)) && return 0
                sleep 0.5
            done
        done
        kill -TERM "$pid" 2>/dev/null || true
        fail "key $1 did not lead to '$2': $(cat err.txt)"
    }
    wait_for "lipids ("
    press_until p "wrote declash-view.png"
    press_until F5 "scene rebuilt"
    sleep 2
    ! grep -q "solver at rest" err.txt || fail "the solver ran while paused: $(cat err.txt)"
    press_until space "solver at rest"
    # Camera: with the panels hidden (U) and the scene at rest the picture depends on the view
    # only: a drag (orbit) changes it, R (reset view) brings back the very same pixels.
    mv declash-view.png panels.png
    press_until u "panels hidden"
    press_until p "wrote declash-view.png"
    mv declash-view.png before.png
    keys drag:300,240,420,200
    press_until p "wrote declash-view.png"
    mv declash-view.png orbited.png
    press_until r "view reset"
    press_until p "wrote declash-view.png"
    if cmp -s before.png orbited.png; then fail "dragging the mouse did not change the view"; fi
    cmp before.png declash-view.png || fail "R did not restore the view"
    mv panels.png declash-view.png
    kill -TERM "$pid"
    local rc=0
    wait "$pid" || rc=$?
    expect_eq "exit code after SIGTERM" "$rc" 0
    grep -q "closed after" err.txt || fail "no closing report: $(cat err.txt)"
    stats declash-view.png
    expect_eq "screenshot width" "$(json_get declash-view.png.json width)" 640
    expect_eq "screenshot height" "$(json_get declash-view.png.json height)" 480
    expect_py "screenshot has many colours" 'int(a[0]) >= 64' "$(json_get declash-view.png.json colours)"
    local ours cli
    ours=$(sed -n 's/.*solver at rest after \([0-9]*\) iterations.*/\1/p' err.txt)
    "$DECLASH" vesicle "${SMALL[@]}" -o cli.cif --report cli.json -q || fail "declash vesicle exited $?"
    expect_eq "iterations to rest (viewer vs declash vesicle)" "$ours" "$(json_get cli.json iterations)"
    echo "ok: keys P, F5, Space; $(grep 'solver at rest' err.txt)"
}

# bad_input: bad options and unusable outputs exit 2 with a message and write nothing.
case_bad_input() {
    local rc
    expect_rc2() { # WHAT ARGS...
        local what=$1
        shift
        rc=0
        "$@" >out.txt 2>err.txt || rc=$?
        expect_eq "exit code of $what" "$rc" 2
        [[ -s err.txt ]] || fail "$what: no message on stderr"
    }
    expect_rc2 "unknown option" "$VIEW" --no-such-option
    expect_rc2 "--lipids with --atoms" "$VIEW" --lipids 300 --atoms 40000 --frames 1
    expect_rc2 "missing preset" "$VIEW" --preset missing.json --frames 1
    echo '{"format": "declash-preset", "version": 1, "no_such_key": 1}' >bad.json
    expect_rc2 "preset with an unknown key" "$VIEW" --preset bad.json --frames 1
    grep -q no_such_key err.txt || fail "the message does not name the bad key: $(cat err.txt)"
    expect_rc2 "--until-rest with --paused" "$VIEW" --until-rest --paused --screenshot a.png
    expect_rc2 "tiny width" "$VIEW" --width 10 --frames 1 --screenshot a.png
    expect_rc2 "screenshot in a missing directory" "$VIEW" --frames 1 --screenshot nodir/a.png
    echo keep >exists.png
    expect_rc2 "existing screenshot without --overwrite" "$VIEW" --frames 1 --screenshot exists.png
    expect_eq "existing file untouched" "$(cat exists.png)" keep
    expect_rc2 "one path for two outputs" "$VIEW" --frames 1 --screenshot a.png --screenshot-first a.png
    [[ ! -e a.png ]] || fail "a.png was written despite the error"
    # No display at all: a clear message, not a crash.
    expect_rc2 "no display" env -u DISPLAY -u WAYLAND_DISPLAY "$VIEW" --frames 1 --screenshot a.png
    if command -v xvfb-run >/dev/null; then
        expect_rc2 "missing lipid file" view --lipid missing.pdb --frames 1 --screenshot a.png
        grep -q missing.pdb err.txt || fail "the message does not name the file: $(cat err.txt)"
        expect_rc2 "vesicle too small" view --lipids 20 --frames 1 --screenshot a.png
    fi
    [[ ! -e a.png ]] || fail "a.png was written despite the errors"
    echo "ok: bad input refused with exit 2"
}

# gpu_backend: declash-view --backend gpu draws straight from the GpuSolver's storage buffers.
# Paused on the measured initial poses, its picture is the CPU backend's pixel for pixel (same
# poses, same states, same renderer: the instances come from the solver's buffers instead of a
# snapshot). Run until rest, its export is the file `declash vesicle --backend gpu` writes, byte
# for byte, and its last frame has no colliding (red) molecule. No OpenGL 4.5: exit 2, said plainly.
case_gpu_backend() {
    need_display
    need_popc
    need_python
    local b rc
    for b in cpu gpu; do
        view --backend "$b" "${SMALL[@]}" --paused --frames 2 --no-ui --width 320 --height 240 \
            --screenshot "paused_$b.png" 2>err.txt || fail "declash-view --backend $b exited $?: $(cat err.txt)"
    done
    stats paused_gpu.png
    expect_py "the paused GPU frame shows colliding molecules" 'int(a[0]) >= 1000' "$(json_get paused_gpu.png.json red)"
    cmp -s paused_cpu.png paused_gpu.png || fail "the GPU backend's picture differs from the CPU backend's"
    view --backend gpu "${SMALL[@]}" --until-rest --no-ui --width 320 --height 240 --screenshot last.png \
        --export view.cif 2>err.txt || fail "declash-view --backend gpu --until-rest exited $?: $(cat err.txt)"
    grep -q "pose trials are not implemented on the GPU" err.txt || fail "no note that pose trials are off"
    stats last.png
    expect_eq "red pixels after rest (gpu)" "$(json_get last.png.json red)" 0
    expect_py "frame after rest is green (gpu)" 'int(a[0]) >= 1000' "$(json_get last.png.json green)"
    "$DECLASH" vesicle --backend gpu "${SMALL[@]}" -o cli.cif -q 2>/dev/null || fail "declash vesicle --backend gpu exited $?"
    cmp -s view.cif cli.cif || fail "the viewer's GPU export differs from declash vesicle --backend gpu"
    run_rc_view() { local __rc=0; "$@" >out.txt 2>err.txt || __rc=$?; rc=$__rc; }
    run_rc_view env MESA_GL_VERSION_OVERRIDE=3.3 LIBGL_ALWAYS_SOFTWARE=1 xvfb-run -a -s "-screen 0 1280x1024x24" \
        "$VIEW" --backend gpu "${SMALL[@]}" --frames 1 --screenshot no.png
    expect_eq "exit code without OpenGL 4.5" "$rc" 2
    grep -q "\-\-backend gpu: no OpenGL 4.5 compute-capable device found" err.txt ||
        fail "unclear message without OpenGL 4.5: $(cat err.txt)"
    [[ ! -e no.png ]] || fail "wrote no.png without a device"
    echo "ok: paused frames identical, export == CLI, $(cat last.png.json)"
}

"case_$CASE"
