#!/usr/bin/env bash
# Reproduces the "before" hydrostatic-tank table of docs/validation.md from CSV frames, for any
# build of `sph`: BIN (an `sph` binary, e.g. one built at commit 577a009 in a worktree), DIR (a
# scratch folder), SCENE_DM (that checkout's scenes/validation/hydrostatic_tank.ron).
# Needs only python3; uses analyse_csv.py and make_table.py beside this script.
set -u
HERE=$(cd "$(dirname "$0")" && pwd)
BIN=${BIN:-/tmp/sph-before}
DIR=${DIR:-/tmp/hydro_before}
SCENE_DM=${SCENE_DM:-/tmp/before/scenes/validation/hydrostatic_tank.ron}
mkdir -p "$DIR"
cp "$HERE/analyse_csv.py" "$DIR/analyse.py"
cp "$HERE/make_table.py" "$DIR/make_table.py"
SCENE_P=$DIR/hydrostatic_tank_particles.ron
cd "$DIR"
# Copy of the scene with particle walls (only the domain tuple changes).
sed 's/friction: 0.0)/friction: 0.0, walls: Particles)/' "$SCENE_DM" > "$SCENE_P"
grep -q 'walls: Particles' "$SCENE_P" || { echo "scene copy failed"; exit 1; }
mkdir -p results runs

# one_run SPACING METHOD WALLS DT DURATION [TIMEOUT_S]
one_run() {
  local sp=$1 m=$2 w=$3 dt=$4 dur=$5 tmo=${6:-0}
  local scene=$SCENE_DM; [ "$w" = Particles ] && scene=$SCENE_P
  local every; every=$(python3 -c "print(max(1, round(0.01/$dt)))")
  local tag="s${sp}_${m}_${w}"
  local out="runs/$tag"
  rm -rf "$out"
  local cmd=("$BIN" run "$scene" --format csv --out "$out" --duration "$dur" --every "$every"
             --threads 1 --spacing "$sp" --dt "$dt" --method "$m" --summary "results/$tag.summary.json" --quiet)
  echo "== $tag: ${cmd[*]}"
  local t0 t1 rc
  t0=$(date +%s.%N)
  if [ "$tmo" -gt 0 ]; then
    timeout -s INT "$tmo" "${cmd[@]}" > "results/$tag.stdout" 2> "results/$tag.stderr"; rc=$?
  else
    "${cmd[@]}" > "results/$tag.stdout" 2> "results/$tag.stderr"; rc=$?
  fi
  t1=$(date +%s.%N)
  python3 - "$tag" "$sp" "$m" "$w" "$dt" "$dur" "$every" "$rc" "$t0" "$t1" "${cmd[*]}" <<'PY'
import json, sys
tag, sp, m, w, dt, dur, every, rc, t0, t1, cmd = sys.argv[1:]
json.dump(dict(tag=tag, spacing=float(sp), method=m, walls=w, dt=float(dt), duration=float(dur),
               every=int(every), rc=int(rc), wall_s=float(t1) - float(t0), cmd=cmd),
          open(f"results/{tag}.meta.json", "w"), indent=1)
PY
  echo "   rc=$rc  wall=$(python3 -c "print(round($t1-$t0,1))") s"
  python3 analyse.py "$out" --dt "$dt" --every "$every" --spacing "$sp" \
      --summary "results/$tag.summary.json" --json "results/$tag.analysis.json" > "results/$tag.analysis.txt" 2>&1
  cat "results/$tag.analysis.txt" | cut -c1-400
  rm -rf "$out"   # CSV frames are big
}

for sp in 0.04 0.02; do
  if [ $sp = 0.04 ]; then dtw=0.0002; dti=0.004; else dtw=0.0001; dti=0.002; fi
  for w in DensityMap Particles; do
    one_run $sp wcsph  $w $dtw 1.0
    one_run $sp pcisph $w $dti 1.0
    one_run $sp dfsph  $w $dti 1.0
    one_run $sp pbf    $w $dti 1.0
  done
done
# Finest resolution last, DensityMap walls only, 25 min wall-time cap each.
one_run 0.01 wcsph DensityMap 0.00005 0.6 1500
one_run 0.01 dfsph DensityMap 0.001   0.6 1500

python3 make_table.py
