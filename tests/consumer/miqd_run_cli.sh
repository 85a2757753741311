#!/usr/bin/env bash
# miqd-run's command line (examples/run/cli.hpp), one group per ctest test:
#   help      --help wins over every other flag and shows each flag's default and value;
#             --version; an unknown flag is refused with the nearest accepted one; --list
#             shows the tasks' sizes and the algorithms
#   resume    --resume with only --out continues a finished run from its config.json; a
#             contradicting flag is named; a run without --out gets a new timestamped folder
#   evaluate  evaluate --best replays the fittest elite and gives back its fitness exactly;
#             its errors name what is wrong
#   video     evaluate --video films the replay of a MaMuJoCo elite: its return is still the
#             archive's fitness, the MP4 and the GIF hold one frame per --every steps at the
#             size and rate asked (ffprobe); gallery tiles spread elites, the best first; the
#             video flags' errors
# usage: miqd_run_cli.sh GROUP MIQD_RUN WORK_DIR
set -uo pipefail
group=$1 work=$3
run=$(cd "$(dirname "$2")" && pwd)/$(basename "$2")  # the resume group runs it from another folder
rm -rf "$work" && mkdir -p "$work" || exit 1
common=(--task coop-point --algo map-elites --seed 1 --batch 8 --init-teams 16 --episode-length 30
        --archive grid:8x8 --threads 1)
failures=0

# metrics.csv (file $1, or stdin) without its timing columns, from the first time_ column on:
# they vary from run to run.
rows() {
  awk -F, 'NR == 1 { n = NF; for (i = 1; i <= NF; i++) if ($i ~ /^time_/) { n = i - 1; break } }
           { line = $1; for (i = 2; i <= n; i++) line = line "," $i; print line }' "${1:--}"
}
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
# expect NAME RC PATTERN -- ARGS...: miqd-run must exit with RC and print PATTERN (stdout
# and stderr together).
expect() {
  local name=$1 want=$2 pattern=$3
  shift 4
  local text rc
  text=$(timeout 60 "$run" "$@" 2>&1)
  rc=$?
  [[ $rc == "$want" ]] || fail "$name: exit code $rc, wanted $want: $text"
  grep -qF -- "$pattern" <<<"$text" || fail "$name: output lacks '$pattern': $text"
}
# The value of COLUMN in the last row of a CSV file.
last_value() { python3 -c 'import csv, sys; print(list(csv.DictReader(open(sys.argv[1])))[-1][sys.argv[2]])' "$@"; }

case $group in
help)
  help=$("$run" --help) || fail "--help exited non-zero"
  for flag in task algo seed iterations batch init-teams episode-length threads archive out checkpoint-every \
              pictures config resume force list version; do
    grep -q -- "--$flag\b" <<<"$help" || fail "--help does not list --$flag"
  done
  grep -q -- "--seed N .*\[default: 0\]" <<<"$help" || fail "--help lacks --seed's placeholder and default"
  grep -q -- "\[default: map-elites\]" <<<"$help" || fail "--help lacks --algo's default"
  grep -q -- "\[default: $(nproc), the hardware threads\]" <<<"$help" || fail "--threads' default is not the hardware threads"
  grep -q -- "runs/<algo>-<task>-<YYYYmmdd-HHMMSS>" <<<"$help" || fail "--help lacks the default output folder"
  # --help wins, whatever comes with it or after it.
  for args in "--help --bogus" "--seed x --help" "--help --seed" "-h --iteration 3" "--iterations 3 --help --force --resume"; do
    # shellcheck disable=SC2086
    out=$("$run" $args 2>&1)
    rc=$?
    [[ $rc == 0 && $out == "$help" ]] || fail "'$args' did not print the help (exit $rc): $out"
  done
  "$run" evaluate --help | grep -q -- "--best" || fail "evaluate --help does not list --best"
  version=$(sed -n 's/.*MIQD_VERSION_STRING "\(.*\)"/\1/p' "$(dirname "$0")/../../include/miqd/version.hpp")
  expect "--version" 0 "miqd $version" -- --version
  expect "unknown flag" 2 "did you mean --iterations?" -- --iteration 3
  expect "unknown flag, = form" 2 "did you mean --episode-length?" -- --episode-lenght=3
  expect "single dash" 2 "did you mean --seed?" -- -seed 3
  expect "unknown evaluate flag" 2 "did you mean --best?" -- evaluate --out "$work" --bset
  expect "stray word" 2 "unexpected argument 'evalute'" -- evalute
  expect "no value" 2 "--seed" -- --seed
  # --list: the sizes come from the environments themselves.
  list=$("$run" --list) || fail "--list exited non-zero"
  if grep -q "^ *halfcheetah" <<<"$list"; then
    grep -Eq '^ *halfcheetah-2x3 +2 +11 11 +3 3 +2 +grid:32x32 ' <<<"$list" ||
      fail "--list lacks halfcheetah-2x3's sizes: $list"
    grep -Eq '^ *ant-4x2 +4 +39 39 39 39 +2 2 2 2 +4 +grid:6x6x6x6 ' <<<"$list" || fail "--list lacks ant-4x2's sizes: $list"
  else
    echo "skipped: the MaMuJoCo rows of --list (this miqd-run has no MuJoCo)"
  fi
  grep -Eq '^ *coop-point +2 ' <<<"$list" || fail "--list lacks coop-point"
  grep -q "miqd-no-mi .*mutual-information" <<<"$list" || fail "--list lacks the algorithms' descriptions: $list"
  ;;

resume)
  "$run" "${common[@]}" --iterations 3 --checkpoint-every 1 --out "$work/r" >/dev/null 2>&1 || fail "first run failed"
  # Only --out (and the new total): every other setting comes from the folder's config.json.
  "$run" --out "$work/r" --resume --iterations 5 >/dev/null 2>"$work/resume.err" || fail "resume failed: $(cat "$work/resume.err")"
  [[ $(cut -d, -f1 "$work/r/metrics.csv" | tail -n +2 | tr '\n' ' ') == "0 1 2 3 4 5 " ]] ||
    fail "metrics.csv after the resume: $(cat "$work/r/metrics.csv")"
  grep -q '"iterations": 5' "$work/r/config.json" || fail "config.json does not say the run's new length"
  # The same as a run of 5 iterations at once (all columns but the seconds).
  "$run" "${common[@]}" --iterations 5 --out "$work/whole" >/dev/null 2>&1 || fail "reference run failed"
  [[ $(rows "$work/r/metrics.csv") == "$(rows "$work/whole/metrics.csv")" ]] ||
    fail "the resumed run differs from the uninterrupted one"
  # Flags that agree, and those that may differ, are accepted; one that contradicts is named.
  "$run" "${common[@]}" --threads 2 --checkpoint-every 2 --iterations 6 --out "$work/r" --resume >/dev/null 2>&1 ||
    fail "resume with agreeing flags failed"
  expect "contradicting --seed" 2 "--resume: --seed 3 contradicts config.json's seed 1" -- --out "$work/r" --resume --seed 3
  expect "contradicting --algo" 2 "--algo pga-me contradicts config.json's algo map-elites" -- \
    --out "$work/r" --resume --algo pga-me
  expect "--resume without --out" 2 "--resume needs --out" -- --resume
  # Fewer iterations than the run has done: refused, config.json kept.
  before=$(cat "$work/r/config.json")
  expect "--resume --iterations below the checkpoint" 2 "is already at iteration 6; give --iterations 6 or more" -- \
    --out "$work/r" --resume --iterations 2
  [[ $(cat "$work/r/config.json") == "$before" ]] || fail "a refused --resume --iterations rewrote config.json"
  # metrics.csv ahead of the checkpoint (as after a kill between two): the resume says which
  # rows it drops and computes again.
  "$run" "${common[@]}" --iterations 5 --checkpoint-every 3 --out "$work/ahead" >/dev/null 2>&1 || fail "run to 5 failed"
  mv "$work/ahead/checkpoint.bin.prev" "$work/ahead/checkpoint.bin"
  expect "metrics.csv ahead of the checkpoint" 0 \
    "metrics.csv had rows to iteration 5; the checkpoint is at 3: rows 4-5 are dropped and computed again" -- \
    --out "$work/ahead" --resume
  # A folder without config.json holds no run: --resume refuses it, saying what it holds,
  # and writes nothing (no default run is started there).
  mkdir -p "$work/empty" "$work/lock-only"
  expect "--resume in an empty folder" 2 "--resume: --out '$work/empty' holds no config.json, so it holds no run to continue (it is empty)" -- \
    --out "$work/empty" --resume
  [[ -z $(ls -A "$work/empty") ]] || fail "--resume in an empty folder wrote $(ls -A "$work/empty")"
  : >"$work/lock-only/miqd-run.lock"
  expect "--resume with only a lock file" 2 "(it holds miqd-run.lock)" -- --out "$work/lock-only" --resume
  # Killed while writing config.json (only the lock and config.json.tmp left, nothing
  # computed): a --resume that states the run starts it from the beginning; a bare one is
  # still refused.
  mkdir -p "$work/start-only"
  : >"$work/start-only/miqd-run.lock"
  printf '{"task": "coop' >"$work/start-only/config.json.tmp"
  expect "bare --resume after a kill during config.json" 2 "(it holds" -- --out "$work/start-only" --resume
  expect "--resume stating the run after a kill during config.json" 0 "starting it from the beginning with the settings given" -- \
    "${common[@]}" --seed 9 --iterations 2 --out "$work/start-only" --resume
  "$run" "${common[@]}" --seed 9 --iterations 2 --out "$work/start-ref" >/dev/null 2>&1 || fail "seed 9 reference failed"
  [[ $(rows "$work/start-only/metrics.csv") == "$(rows "$work/start-ref/metrics.csv")" ]] ||
    fail "a --resume stating the run after a kill during config.json is not the run itself"
  [[ ! -e $work/start-only/config.json.tmp ]] || fail "the temporary config.json.tmp was left"
  # config.json comes before any work: a run killed in its first moments (here as soon as
  # config.json exists, maybe before its first checkpoint) is resumed with its own settings.
  "$run" "${common[@]}" --seed 7 --iterations 3 --out "$work/early" >/dev/null 2>&1 &
  pid=$!
  for _ in $(seq 2000); do [[ -e $work/early/config.json ]] && break; sleep 0.005; done
  kill -KILL "$pid"; wait "$pid" 2>/dev/null
  [[ -e $work/early/config.json ]] || fail "no config.json in the run's first moments"
  "$run" --out "$work/early" --resume >/dev/null 2>"$work/early.err" || fail "resume of an early kill: $(cat "$work/early.err")"
  "$run" "${common[@]}" --seed 7 --iterations 3 --out "$work/early-ref" >/dev/null 2>&1 || fail "seed 7 reference failed"
  [[ $(rows "$work/early/metrics.csv") == "$(rows "$work/early-ref/metrics.csv")" ]] ||
    fail "a run killed in its first moments did not resume with its own settings"
  # A run without --out: a new folder runs/<algo>-<task>-<date>-<time>, never an earlier one's.
  mkdir -p "$work/cwd"
  for k in 1 2; do
    (cd "$work/cwd" && "$run" "${common[@]}" --iterations 1 >/dev/null 2>&1) || fail "run $k without --out failed"
  done
  mapfile -t made < <(cd "$work/cwd" && ls -d runs/*)
  [[ ${#made[@]} == 2 ]] || fail "two runs without --out made ${#made[@]} folders: ${made[*]}"
  for d in "${made[@]}"; do
    [[ $d =~ ^runs/map-elites-coop-point-[0-9]{8}-[0-9]{6}(-[0-9]+)?$ ]] || fail "folder name '$d'"
    [[ -s $work/cwd/$d/metrics.csv ]] || fail "$d holds no metrics.csv"
  done
  ;;

evaluate)
  "$run" "${common[@]}" --iterations 4 --checkpoint-every 2 --out "$work/e" >/dev/null 2>&1 || fail "run failed"
  # A second session, so that the elites' origins survive a resume.
  "$run" --out "$work/e" --resume --iterations 6 >/dev/null 2>&1 || fail "resume failed"
  "$run" evaluate --out "$work/e" --best >"$work/best.csv" 2>"$work/best.err" || fail "evaluate --best: $(cat "$work/best.err")"
  # The step table: a header and one row per step of the run's episode length.
  [[ $(head -1 "$work/best.csv") == "step,reward,feature_0,feature_1" ]] || fail "step header: $(head -1 "$work/best.csv")"
  [[ $(sed -n '31p' "$work/best.csv") == 30,* && -z $(sed -n '32p' "$work/best.csv") ]] ||
    fail "the step table is not 30 rows then a blank line"
  tail -2 "$work/best.csv" >"$work/summary.csv"
  got=$(last_value "$work/summary.csv" return)
  stored=$(last_value "$work/summary.csv" archive_fitness)
  max=$(last_value "$work/e/metrics.csv" max_fitness)
  python3 -c 'import sys; a, b, c = map(float, sys.argv[1:]); sys.exit(not (a == b and abs(a - c) <= 1e-9 * max(1, abs(c))))' \
    "$got" "$stored" "$max" || fail "evaluate --best: return $got, archive fitness $stored, metrics.csv max fitness $max"
  # The rewards of the step table add up to the return.
  python3 -c 'import csv, sys
rows = list(csv.reader(open(sys.argv[1])))[1:31]
sys.exit(abs(sum(float(r[1]) for r in rows) - float(sys.argv[2])) > 1e-5)' "$work/best.csv" "$got" ||
    fail "the rewards do not add up to the return"
  # Every elite gives back its own fitness (its cell from the archive files).
  cells=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["occupied"])' "$work/e/archive/archive.json")
  [[ $cells -gt 1 ]] || fail "the archive holds $cells elites"
  cell=$(sed -n '$p' "$work/summary.csv" | cut -d, -f1)
  "$run" evaluate --out "$work/e" --cell "$cell" | tail -2 >"$work/cell.csv" || fail "evaluate --cell $cell failed"
  cmp -s "$work/cell.csv" "$work/summary.csv" || fail "--cell $cell differs from --best"
  # Another episode length or seed replays the team, with another return.
  "$run" evaluate --out "$work/e" --best --episode-length 10 >"$work/short.csv" 2>/dev/null || fail "--episode-length 10 failed"
  [[ $(sed -n '11p' "$work/short.csv") == 10,* && -z $(sed -n '12p' "$work/short.csv") ]] || fail "--episode-length 10: not 10 rows"
  "$run" evaluate --out "$work/e" --seed 12345 >/dev/null 2>&1 || fail "--seed failed"
  # Errors name what is wrong.
  expect "no folder" 2 "no such folder" -- evaluate --out "$work/none"
  mkdir -p "$work/empty"
  expect "no run" 2 "holds no config.json" -- evaluate --out "$work/empty"
  cp "$work/e/config.json" "$work/empty/"
  expect "no checkpoint" 2 "holds no checkpoint" -- evaluate --out "$work/empty"
  expect "cell out of range" 2 "--cell 64 is out of range: the archive has 64 cells" -- evaluate --out "$work/e" --cell 64
  # The first empty cell: the first one evaluate refuses.
  empty_cell=none
  for c in $(seq 0 63); do
    if ! "$run" evaluate --out "$work/e" --cell "$c" >/dev/null 2>"$work/cell.err"; then empty_cell=$c; break; fi
  done
  grep -q "cell $empty_cell is empty" "$work/cell.err" || fail "an empty cell is not named: $(cat "$work/cell.err")"
  expect "--cell and --best" 2 "--best" -- evaluate --out "$work/e" --cell 1 --best
  expect "evaluate without --out" 2 "--out DIR is required" -- evaluate
  expect "training flag" 2 "--task is a training flag" -- evaluate --out "$work/e" --task coop-point
  ;;

video)
  command -v ffprobe >/dev/null || { echo "video: ffprobe is not installed: skipped"; exit 0; }
  cheetah=(--task halfcheetah-2x3 --algo map-elites --seed 2 --batch 4 --init-teams 8 --episode-length 30
           --archive grid:4x4 --threads 1 --iterations 1)
  "$run" "${cheetah[@]}" --out "$work/v" >/dev/null 2>&1 || fail "run failed"
  "$run" evaluate --out "$work/v" --best --video "$work/best.mp4" --size 96x64 --every 2 \
    >"$work/best.csv" 2>"$work/video.err" || fail "evaluate --video: $(cat "$work/video.err")"
  grep -q "wrote $work/best.mp4: 16 frames of 96x64 at 10 fps" "$work/video.err" || fail "no report: $(cat "$work/video.err")"
  tail -2 "$work/best.csv" >"$work/summary.csv"
  got=$(last_value "$work/summary.csv" return)
  stored=$(last_value "$work/summary.csv" archive_fitness)
  [[ $got == "$stored" ]] || fail "with the video, the return $got is not the archive's fitness $stored"
  probe() {
    ffprobe -v error -count_frames -select_streams v:0 \
      -show_entries stream=codec_name,width,height,r_frame_rate,nb_read_frames -of csv=p=0 "$1"
  }
  # the reset state and every second step of 30: 16 frames at 1 / (0.05 s x 2) = 10 fps
  [[ $(probe "$work/best.mp4") == "h264,96,64,10/1,16" ]] || fail "the MP4: $(probe "$work/best.mp4")"
  "$run" evaluate --out "$work/v" --best --gif "$work/best" --size 64x48 --fps 5 >/dev/null 2>&1 || fail "--gif failed"
  [[ $(probe "$work/best.gif") == "gif,64,48,5/1,31" ]] || fail "the GIF: $(probe "$work/best.gif")"
  ls "$work"/*.part.* >/dev/null 2>&1 && fail "a temporary video file was left behind"
  expect "size without video" 2 "give --video FILE" -- evaluate --out "$work/v" --size 96x64
  expect "odd size" 2 "an MP4 needs an even width and height" -- evaluate --out "$work/v" --video "$work/x.mp4" --size 95x64
  expect "bad size" 2 "--size must be WxH" -- evaluate --out "$work/v" --video "$work/x.mp4" --size 96
  expect "bad fps" 2 "--fps must be a number" -- evaluate --out "$work/v" --video "$work/x.mp4" --fps 0
  # gallery: the fittest elite first, then the spread ones, tiled 2 x 2; every replay gave
  # back its archive fitness (gallery checks it), no tile is left behind.
  "$run" gallery --out "$work/v" --cells 4 --video "$work/gallery.mp4" --size 96x64 \
    >/dev/null 2>"$work/gallery.err" || fail "gallery: $(cat "$work/gallery.err")"
  best_cell=$(sed -n '$p' "$work/summary.csv" | cut -d, -f1)
  grep -q "gallery 1/4: cell $best_cell " "$work/gallery.err" || fail "the gallery does not start with the best cell $best_cell"
  [[ $(grep -c "gallery [0-9]/4: cell" "$work/gallery.err") == 4 ]] || fail "not 4 elites: $(cat "$work/gallery.err")"
  [[ $(grep "gallery [0-9]/4: cell" "$work/gallery.err" | awk '{print $5}' | sort -u | wc -l) == 4 ]] ||
    fail "the gallery repeats a cell"
  [[ $(probe "$work/gallery.mp4") == "h264,192,128,20/1,31" ]] || fail "the gallery: $(probe "$work/gallery.mp4")"
  "$run" gallery --out "$work/v" --cells 3 --gif "$work/gallery" --size 64x48 --every 3 >/dev/null 2>&1 ||
    fail "gallery --gif failed"
  [[ $(probe "$work/gallery.gif") == "gif,128,96,20/3,11" ]] || fail "the gallery GIF: $(probe "$work/gallery.gif")"
  ls "$work"/*.part.* "$work"/*tile* >/dev/null 2>&1 && fail "a temporary video file was left behind"
  expect "gallery without video" 2 "--video FILE (or --gif FILE) is required" -- gallery --out "$work/v"
  expect "gallery cells" 2 "--cells: expected an integer >= 1" -- gallery --out "$work/v" --cells 0 --video "$work/g.mp4"
  "$run" "${common[@]}" --iterations 1 --out "$work/c" >/dev/null 2>&1 || fail "coop-point run failed"
  expect "no picture" 2 "films MaMuJoCo tasks" -- evaluate --out "$work/c" --video "$work/c.mp4"
  expect "no gallery" 2 "films MaMuJoCo tasks" -- gallery --out "$work/c" --video "$work/c.mp4"
  [[ -e $work/x.mp4 || -e $work/c.mp4 ]] && fail "a refused video left a file"
  ;;

*) echo "unknown group '$group'" >&2; exit 2 ;;
esac

if ((failures)); then
  echo "$group: $failures failure(s)" >&2
  exit 1
fi
echo "$group: all checks passed"
