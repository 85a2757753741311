#!/usr/bin/env bash
# Faults and bad input for miqd-run, one group per ctest test (docs/pages/reliability.md
# lists them):
#   folder   unwritable --out refused before any work; run files of another run (or someone
#            else's) refused without --resume/--force; a directory or FIFO as checkpoint.bin;
#            a resume from .prev keeps .prev
#   lock     a second miqd-run on the same folder names the holder's pid and exits non-zero
#   kill     kill -9 at many moments leaves a valid checkpoint and a metrics.csv that is a
#            prefix of the uninterrupted run's, and --resume then ends exactly as that run
#   signals  SIGTERM / SIGINT: checkpoint, resume hint, exit 143 / 130, exact resume; a
#            second signal exits at once
#   exit     a finished run exits within seconds beside two busy loops; a drawing that
#            hangs is stopped at the time limit and by a signal, and outlives no run
#   config   config file and flag values refused with a message naming the key or flag
# usage: miqd_run_faults.sh GROUP MIQD_RUN WORK_DIR
set -uo pipefail
group=$1 run=$2 work=$3
here=$(cd "$(dirname "$0")" && pwd)
# Debian's interpreter, which has numpy (python3-numpy), before whatever python3 PATH finds.
py=$([[ -x /usr/bin/python3 ]] && echo /usr/bin/python3 || echo python3)
rm -rf "$work" && mkdir -p "$work" || exit 1
common=(--task coop-point --algo map-elites --seed 3 --batch 8 --init-teams 16 --episode-length 30
        --archive grid:8x8 --threads 2)
failures=0

fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }
# metrics.csv (file $1, or stdin) without its timing columns, from the first time_ column on:
# they vary from run to run.
rows() {
  awk -F, 'NR == 1 { n = NF; for (i = 1; i <= NF; i++) if ($i ~ /^time_/) { n = i - 1; break } }
           { line = $1; for (i = 2; i <= n; i++) line = line "," $i; print line }' "${1:--}"
}
# expect_refusal NAME RC_WANTED PATTERN -- ARGS...: runs miqd-run, which must exit with
# RC_WANTED ("nonzero" for any failure) within 30 s, print PATTERN and start no work.
expect_refusal() {
  local name=$1 want=$2 pattern=$3
  shift 4
  local err rc
  err=$(timeout 30 "$run" "$@" 2>&1 >/dev/null)
  rc=$?
  if [[ $rc == 124 ]]; then fail "$name: miqd-run hung"; return; fi
  if [[ $want == nonzero && $rc == 0 ]] || [[ $want != nonzero && $rc != "$want" ]]; then
    fail "$name: exit code $rc, wanted $want; stderr: $err"
  fi
  if ! grep -qF -- "$pattern" <<<"$err"; then fail "$name: message lacks '$pattern': $err"; fi
  if grep -q "random teams" <<<"$err"; then fail "$name: work started before the refusal: $err"; fi
}
# Waits (up to 30 s) until FILE exists and is not empty.
wait_for() {
  for _ in $(seq 300); do [[ -s $1 ]] && return 0; sleep 0.1; done
  fail "timed out waiting for $1"
  return 1
}

case $group in
folder)
  # 1. Unwritable --out: as root only a file system that refuses everyone shows it (/proc).
  expect_refusal "read-only /proc folder" 1 "--out '/proc/1' is not writable" -- \
    "${common[@]}" --iterations 100000 --out /proc/1
  touch "$work/plain-file"
  expect_refusal "parent is a file" 1 "$work/plain-file/run" -- "${common[@]}" --out "$work/plain-file/run"
  expect_refusal "--out is a file" 1 "--out '$work/plain-file' is a file" -- "${common[@]}" --out "$work/plain-file"
  if [[ $(id -u) == 0 ]]; then
    echo "skipped: chmod 0555 folder (root writes into it anyway)"
  else
    mkdir -p "$work/ro" && chmod 0555 "$work/ro"
    expect_refusal "chmod 0555 folder" 1 "--out '$work/ro' is not writable" -- \
      "${common[@]}" --iterations 100000 --out "$work/ro"
    chmod 0755 "$work/ro"
  fi

  # 6. Any run file, not only checkpoint.bin, means: refuse without --resume or --force.
  mkdir -p "$work/prev-only" "$work/foreign"
  printf 'not ours\n' >"$work/prev-only/checkpoint.bin.prev"
  printf '{"foreign-marker": 1}\n' >"$work/foreign/config.json"
  printf 'a,b\n1,2\n' >"$work/foreign/metrics.csv"
  expect_refusal "checkpoint.bin.prev only" 2 "checkpoint.bin.prev" -- \
    "${common[@]}" --iterations 2 --out "$work/prev-only"
  expect_refusal "foreign config.json" 2 "--force" -- "${common[@]}" --iterations 2 --out "$work/foreign"
  grep -q foreign-marker "$work/foreign/config.json" || fail "a refused start changed config.json"
  expect_refusal "--force with --resume" 2 "--force and --resume" -- \
    "${common[@]}" --out "$work/foreign" --force --resume
  "$run" "${common[@]}" --iterations 2 --out "$work/foreign" --force >/dev/null 2>&1 || fail "--force run failed"
  grep -q foreign-marker "$work/foreign/config.json" && fail "--force kept the old config.json"
  [[ $("$run" --help) == *--force* ]] || fail "--help does not document --force"

  # 8 and 7. Reference run, and a run split at 6 whose checkpoint.bin is then damaged.
  "$run" "${common[@]}" --iterations 9 --checkpoint-every 3 --out "$work/ref" >/dev/null 2>&1 || fail "reference run failed"
  split() {
    rm -rf "$work/$1"
    "$run" "${common[@]}" --iterations 6 --checkpoint-every 3 --out "$work/$1" >/dev/null 2>&1 || fail "split run $1 failed"
    rm -f "$work/$1/checkpoint.bin"
  }
  split dir && mkdir "$work/dir/checkpoint.bin"
  expect_refusal "checkpoint.bin is a directory" 1 "$work/dir/checkpoint.bin' is a directory" -- \
    "${common[@]}" --iterations 9 --checkpoint-every 3 --out "$work/dir" --resume
  split fifo && mkfifo "$work/fifo/checkpoint.bin"
  err=$(timeout 60 "$run" "${common[@]}" --iterations 9 --checkpoint-every 3 --out "$work/fifo" --resume 2>&1 >/dev/null)
  rc=$?
  [[ $rc == 0 ]] || fail "resume past a FIFO checkpoint.bin: exit $rc: $err"
  grep -q "not a regular file (a FIFO)" <<<"$err" || fail "the FIFO fallback was not reported: $err"
  [[ -f $work/fifo/checkpoint.bin ]] || fail "the FIFO was not replaced by a checkpoint"
  [[ $(rows "$work/fifo/metrics.csv") == "$(rows "$work/ref/metrics.csv")" ]] || fail "resume past a FIFO is not exact"
  # 7. Damaged checkpoint.bin, resume from .prev (iteration 3) and write one checkpoint only:
  # the good .prev must survive it.
  split damaged && printf 'garbage' >"$work/damaged/checkpoint.bin"
  good=$(sha256sum <"$work/damaged/checkpoint.bin.prev")
  "$run" "${common[@]}" --iterations 4 --checkpoint-every 0 --out "$work/damaged" --resume >/dev/null 2>&1 ||
    fail "resume from .prev failed"
  [[ $(sha256sum <"$work/damaged/checkpoint.bin.prev") == "$good" ]] ||
    fail "the first checkpoint after a fallback rotated the damaged file into .prev"
  ;;

lock)
  "$run" "${common[@]}" --iterations 100000000 --checkpoint-every 0 --out "$work/busy" >"$work/first.log" 2>&1 &
  first=$!
  if wait_for "$work/busy/miqd-run.lock"; then
    expect_refusal "second miqd-run, --resume" 1 "in use by another miqd-run (pid $first" -- \
      "${common[@]}" --out "$work/busy" --resume
    expect_refusal "second miqd-run, --force" 1 "pid $first" -- "${common[@]}" --out "$work/busy" --force
  fi
  kill -KILL "$first"
  wait "$first" 2>/dev/null
  # The kernel dropped the dead holder's lock: its stale lock file does not block a resume.
  "$run" "${common[@]}" --iterations 3 --out "$work/busy" --resume >/dev/null 2>&1 ||
    fail "a stale lock file blocked --resume"
  # Any holder of the lock, e.g. util-linux flock(1) on this shell's descriptor 9.
  if command -v flock >/dev/null; then
    exec 9<>"$work/busy/miqd-run.lock"
    flock -n 9 || fail "flock(1) could not take the lock miqd-run released"
    expect_refusal "lock held by flock(1)" 1 "is in use by another miqd-run" -- \
      "${common[@]}" --out "$work/busy" --resume
    exec 9>&-
  fi
  ;;

kill)
  args=("${common[@]}" --iterations 200 --checkpoint-every 1)
  "$run" "${args[@]}" --out "$work/ref" >/dev/null 2>&1 || fail "reference run failed"
  reference=$(rows "$work/ref/metrics.csv")
  # Watches metrics.csv while a run rewrites it at every iteration: every read is a prefix.
  "$run" "${args[@]}" --out "$work/watched" >/dev/null 2>&1 &
  pid=$!
  # Meanwhile a numpy reader reads the archive as formats.md says: one generation each time.
  "$py" "$here/check_archive_set.py" watch "$work/watched" "$pid" >"$work/watch.log" 2>&1 &
  watcher=$!
  reads=0
  while kill -0 "$pid" 2>/dev/null; do
    if snapshot=$(cat "$work/watched/metrics.csv" 2>/dev/null); then
      reads=$((reads + 1))
      if [[ -z $snapshot || $reference != "$(rows <<<"$snapshot")"* ]]; then
        fail "metrics.csv read during the run is not a prefix of the complete one (${#snapshot} bytes)"
        break
      fi
    fi
  done
  wait "$pid" || fail "watched run failed"
  echo "read metrics.csv $reads times during the run"
  wait "$watcher" || fail "the archive read during the run was not one generation: $(cat "$work/watch.log")"
  cat "$work/watch.log"
  # Twenty moments spread over the run (a checkpoint is written at every iteration, so many
  # land during a write); pictures are off to keep each resume short.
  export MIQD_PLOT_SCRIPT=/nonexistent/miqd_plot.py
  for delay in 0.03 0.07 0.12 0.18 0.25 0.31 0.38 0.46 0.55 0.63 0.72 0.81 0.93 1.04 1.17 1.29 1.43 1.58 1.74 1.9; do
    out="$work/killed-$delay"
    "$run" "${args[@]}" --out "$out" >/dev/null 2>&1 &
    pid=$!
    sleep "$delay"
    kill -KILL "$pid"
    wait "$pid" 2>/dev/null
    if [[ -e $out/metrics.csv ]]; then
      got=$(rows "$out/metrics.csv")
      [[ -n $got && $reference == "$got"* ]] || fail "kill -9 after ${delay}s: metrics.csv is not a prefix (${#got} bytes)"
    fi
    "$py" "$here/check_archive_set.py" check "$out" || fail "kill -9 after ${delay}s: the archive is not one generation"
    "$run" "${args[@]}" --out "$out" --resume >/dev/null 2>"$out.err" || fail "resume after kill -9 at ${delay}s: $(cat "$out.err")"
    [[ $(rows "$out/metrics.csv") == "$reference" ]] || fail "kill -9 at ${delay}s then --resume is not exact"
    # The resumed run's last publish removed what the killed write left.
    left=$(find "$out" -maxdepth 2 -name '*.tmp*')
    [[ -z $left ]] || fail "kill -9 at ${delay}s then --resume left temporaries: $left"
    [[ $(ls "$out/archives" | wc -l) -le 2 ]] || fail "kill -9 at ${delay}s: more than two archive generations kept"
  done
  ;;

signals)
  # Iterations of about a tenth of a second, so that a signal lands inside one.
  slow=(--task coop-point --algo map-elites --seed 5 --batch 300 --init-teams 16 --episode-length 100
        --archive grid:8x8 --threads 2)
  for sig in TERM INT; do
    want=$([[ $sig == TERM ]] && echo 143 || echo 130)
    out="$work/$sig"
    "$run" "${slow[@]}" --iterations 100000 --checkpoint-every 0 --out "$out" >/dev/null 2>"$out.err" &
    pid=$!
    wait_for "$out/metrics.csv" && sleep 1
    kill -"$sig" "$pid"
    wait "$pid"
    rc=$?
    [[ $rc == "$want" ]] || fail "SIG$sig: exit code $rc, wanted $want: $(tail -3 "$out.err")"
    grep -q -- "--out $out --resume" "$out.err" || fail "SIG$sig: no resume command printed: $(tail -3 "$out.err")"
    stopped=$(tail -1 "$out/metrics.csv" | cut -d, -f1)
    [[ $stopped =~ ^[0-9]+$ ]] || fail "SIG$sig: metrics.csv ends with '$stopped'"
    # The checkpoint holds every iteration done: resuming to two more equals a run of as many.
    "$run" "${slow[@]}" --iterations $((stopped + 2)) --out "$out" --resume >/dev/null 2>&1 || fail "SIG$sig: resume failed"
    "$run" "${slow[@]}" --iterations $((stopped + 2)) --out "$out-ref" >/dev/null 2>&1 || fail "SIG$sig: reference run failed"
    [[ $(rows "$out/metrics.csv") == "$(rows "$out-ref/metrics.csv")" ]] || fail "SIG$sig: resume is not exact"
  done
  # A second signal: out at once, whatever the iteration is doing (here: a long one).
  out="$work/twice"
  long=(--task coop-point --algo map-elites --seed 5 --batch 6000 --init-teams 16 --episode-length 200
        --archive grid:8x8 --threads 2)
  "$run" "${long[@]}" --iterations 100000 --checkpoint-every 1 --out "$out" >/dev/null 2>"$out.err" &
  pid=$!
  wait_for "$out/metrics.csv" && sleep 0.5
  kill -TERM "$pid"
  sleep 0.2
  start=$(date +%s%N)
  kill -TERM "$pid"
  wait "$pid"
  rc=$?
  ms=$((($(date +%s%N) - start) / 1000000))
  [[ $rc == 143 ]] || fail "second SIGTERM: exit code $rc, wanted 143"
  [[ $ms -lt 1000 ]] || fail "second SIGTERM: took $ms ms to exit"
  "$run" "${long[@]}" --iterations 1 --out "$out" --resume >/dev/null 2>&1 || fail "resume after a second signal failed"
  ;;

exit)
  # A finished run exits within seconds of its last checkpoint on a busy machine: the last
  # pictures are drawn at normal priority (two busy loops beside it, one per core here).
  busy=()
  for _ in 1 2; do (while :; do :; done) & busy+=($!); done
  out="$work/busy"
  start=$(date +%s.%N)
  MIQD_PYTHON=$py timeout 120 "$run" "${common[@]}" --iterations 20 --checkpoint-every 5 --out "$out" \
    >"$out.log" 2>&1 || fail "run beside two busy loops failed: $(tail -3 "$out.log")"
  end=$(date +%s.%N)
  kill "${busy[@]}"; wait "${busy[@]}" 2>/dev/null
  ran=$(tail -1 "$out/metrics.csv" | awk -F, '{print $NF}')
  late=$(awk -v a="$start" -v b="$end" -v r="$ran" 'BEGIN { printf "%.1f", b - a - r }')
  echo "beside two busy loops: the run took ${ran} s of iterations and exited ${late} s after them"
  awk -v l="$late" 'BEGIN { exit !(l < 15) }' || fail "exited ${late} s after its last iteration beside two busy loops"
  [[ -s $out/archive.png && -s $out/curves.png ]] || fail "the busy run drew no final pictures: $(tail -3 "$out.log")"
  # A drawing that does not end: stopped at the time limit, and by a signal during the wait;
  # neither outlives the run, and the run says how to draw the pictures.
  hang="$work/hanging_plot.py"
  printf 'import time\ntime.sleep(600)\n' >"$hang"
  MIQD_PLOT_SCRIPT=$hang MIQD_PLOT_TIMEOUT=2 timeout 60 "$run" "${common[@]}" --iterations 2 --out "$work/limit" \
    >/dev/null 2>"$work/limit.err"
  rc=$?
  [[ $rc == 0 ]] || fail "a hanging drawing: exit $rc: $(tail -3 "$work/limit.err")"
  grep -q "were not drawn (the drawing took more than 2000 ms)" "$work/limit.err" ||
    fail "the time limit was not reported: $(cat "$work/limit.err")"
  # Not under timeout(1), which would pass its own SIGTERM on to its process group too: the
  # run would see a second signal and exit at once.
  MIQD_PLOT_SCRIPT=$hang "$run" "${common[@]}" --iterations 2 --out "$work/term" >"$work/term.log" 2>&1 &
  pid=$!
  # Once iteration 2's row is written, the run checkpoints (milliseconds) and waits for the
  # final drawing.
  for _ in $(seq 300); do [[ $(tail -1 "$work/term/metrics.csv" 2>/dev/null | cut -d, -f1) == 2 ]] && break; sleep 0.1; done
  sleep 1
  t0=$(date +%s.%N)
  kill -TERM "$pid"
  for _ in $(seq 300); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
  kill -0 "$pid" 2>/dev/null && { fail "SIGTERM during the final drawing: still running after 30 s"; kill -KILL "$pid"; }
  wait "$pid"
  rc=$?
  waited=$(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
  [[ $rc == 0 ]] || fail "SIGTERM during the final drawing: exit $rc: $(tail -3 "$work/term.log")"
  awk -v w="$waited" 'BEGIN { exit !(w < 5) }' || fail "SIGTERM during the final drawing: exited after ${waited} s"
  grep -q "were not drawn (stopped by the signal)" "$work/term.log" || fail "the stop was not reported: $(cat "$work/term.log")"
  sleep 0.2
  pgrep -f "$hang" >/dev/null && { fail "a drawing outlived its run"; pkill -f "$hang"; }
  ;;

config)
  expect_refusal "--threads too many" 2 "--threads" -- "${common[@]}" --threads 100000 --out "$work/t"
  expect_refusal "--out empty" 2 "--out" -- "${common[@]}" --out ""
  expect_refusal "grid trailing x" 2 "--archive 'grid:8x8x'" -- "${common[@]}" --archive grid:8x8x --out "$work/g"
  expect_refusal "grid empty count" 2 "--archive 'grid:8xx8'" -- "${common[@]}" --archive grid:8xx8 --out "$work/g"
  # 5. An archive larger than the machine's memory is refused before anything is allocated,
  # with the bytes of each part and the flag to change.
  expect_refusal "archive larger than memory" 2 "The largest is the archive: make --archive smaller" -- \
    "${common[@]}" --archive grid:60000x60000 --iterations 1 --out "$work/big"
  # One that passes the estimate but not the process's memory limit is still explained.
  (
    ulimit -v 4000000
    expect_refusal "archive out of memory" 1 "out of memory while building the archive (--archive)" -- \
      "${common[@]}" --archive grid:400x400 --iterations 1 --out "$work/big2"
    ((failures == 0))
  ) || fail "an archive too big for the memory limit was not explained"
  if "$run" --config /dev/null 2>&1 | grep -q "no JSON support"; then
    echo "skipped: config file cases (this miqd-run has no JSON support)"
  else
    printf '{"seed": 1}\n{"seed": 2}\n' >"$work/trailing.json"
    expect_refusal "config trailing garbage" 2 "trailing.json" -- --config "$work/trailing.json" --out "$work/c"
    printf '{"seed": 1, "batch": 4, "seed": 2}\n' >"$work/dup.json"
    expect_refusal "config duplicate key" 2 "duplicate key 'seed'" -- --config "$work/dup.json" --out "$work/c"
    printf '{"params": {"miqd": {"intrinsic_weight": 1, "intrinsic_weight": 2}}}\n' >"$work/pdup.json"
    expect_refusal "params duplicate key" 2 "duplicate key 'params.miqd.intrinsic_weight'" -- \
      --config "$work/pdup.json" --out "$work/c"
    # Fractions are checked where they are read, naming the key given.
    printf '{"params": {"pg": {"share": 5.0}}}\n' >"$work/pshare.json"
    expect_refusal "params share above 1" 2 "params.pg.share must be a fraction in [0, 1], got 5" -- \
      --config "$work/pshare.json" --out "$work/c"
    printf '{"params": {"cem": {"elite_fraction": 0}}}\n' >"$work/pelite.json"
    expect_refusal "params elite_fraction 0" 2 "params.cem.elite_fraction must be a fraction in (0, 1], got 0" -- \
      --config "$work/pelite.json" --out "$work/c"
    [[ -e $work/c ]] && fail "a refused config left $(ls -A "$work/c") in --out"
    # Initial teams that are all invalid (weights so large that the actions are NaN): the run
    # stops after initialisation saying why the archive is empty.
    printf '{"params": {"loop": {"init_gain": 1e300}}}\n' >"$work/pnan.json"
    err=$("$run" --config "$work/pnan.json" "${common[@]}" --iterations 2 --out "$work/nan" 2>&1 >/dev/null)
    rc=$?
    [[ $rc == 1 ]] || fail "all-invalid initial teams: exit $rc, wanted 1: $err"
    grep -q "16 of the 16 initial teams were invalid (NaN or inf" <<<"$err" || fail "all-invalid initial teams: $err"
    # Not a regular file: refused at once, neither hanging on a FIFO nor reading /dev/zero.
    mkfifo "$work/config.fifo"
    expect_refusal "config FIFO" 2 "--config '$work/config.fifo': not a regular file (a FIFO)" -- \
      --config "$work/config.fifo" --out "$work/c"
    expect_refusal "config /dev/zero" 2 "--config '/dev/zero': not a regular file (a device or socket)" -- \
      --config /dev/zero --out "$work/c"
    printf '{"resume": "yes"}\n' >"$work/resume.json"
    expect_refusal "config resume string" 2 "key 'resume' must be true or false" -- \
      --config "$work/resume.json" --out "$work/c"
    printf '{"threads": 100000}\n' >"$work/threads.json"
    expect_refusal "config threads" 2 "key 'threads'" -- --config "$work/threads.json" --out "$work/c"
    printf '{"bogus": 1}\n' >"$work/bogus.json"
    expect_refusal "config unknown key" 2 "unknown key 'bogus'" -- --config "$work/bogus.json" --out "$work/c"
    # Algorithm hyper-parameters: wrong types and unknown keys are named by their path...
    printf '{"params": {"miqd": {"intrinsic_weight": "high"}}}\n' >"$work/ptype.json"
    expect_refusal "params wrong type" 2 "params.miqd.intrinsic_weight must be a finite number" -- \
      --config "$work/ptype.json" --out "$work/c"
    printf '{"params": {"pg": {"critic": {"bogus": 1}}}}\n' >"$work/pkey.json"
    expect_refusal "params unknown key" 2 "params.pg.critic: unknown key 'bogus'" -- \
      --config "$work/pkey.json" --out "$work/c"
    # ... and the ones given reach the run (the archive's actors) and its config.json.
    printf '{"params": {"cem": {"parents": "everyone"}}}\n' >"$work/penum.json"
    expect_refusal "params wrong choice" 2 'params.cem.parents must be "batch", "own_samples" or "others"' -- \
      --config "$work/penum.json" --out "$work/c"
    printf '{"params": {"loop": {"actor_hidden": [8]}, "miqd": {"intrinsic_weight": 0.5, "critic_steps": 5}, "cem": {"parents": "own_samples"}}}\n' \
      >"$work/p.json"
    "$run" --config "$work/p.json" "${common[@]}" --algo miqd --iterations 2 --out "$work/p" >/dev/null 2>&1 ||
      fail "a run with params failed"
    grep -q '"intrinsic_weight": 0.5' "$work/p/config.json" || fail "config.json lacks the params given: $(cat "$work/p/config.json")"
    grep -q '"parents": "own_samples"' "$work/p/config.json" || fail "config.json lacks cem.parents: $(cat "$work/p/config.json")"
    grep -q '"sizes": \[[0-9]*, 8, [0-9]*\]' "$work/p/archive/archive.json" ||
      fail "the actors do not have the hidden size given: $(cat "$work/p/archive/archive.json")"
    "$run" --config "$work/p/config.json" --out "$work/p" --resume --iterations 3 >/dev/null 2>&1 ||
      fail "a run with params does not resume from its own config.json"
    # The earlier spellings (params.pg.matd3.*, params.miqd.mi_weight) still read, into the
    # same fields, and config.json is written in the current one; both at once are refused.
    printf '{"params": {"pg": {"matd3": {"batch_size": 48}}, "miqd": {"mi_weight": 0.25}}}\n' >"$work/plegacy.json"
    "$run" --config "$work/plegacy.json" "${common[@]}" --iterations 1 --out "$work/pl" \
      >/dev/null 2>&1 || fail "a config in the earlier spelling was refused"
    "$py" - "$work/pl/config.json" <<'PY' || fail "config.json does not carry the earlier spelling's values: $(cat "$work/pl/config.json")"
import json, sys
p = json.load(open(sys.argv[1]))["params"]
assert p["pg"]["batch_size"] == 48 and "matd3" not in p["pg"], p["pg"]
assert p["miqd"]["intrinsic_weight"] == 0.25 and "mi_weight" not in p["miqd"], p["miqd"]
PY
    printf '{"params": {"pg": {"batch_size": 64, "matd3": {"batch_size": 48}}}}\n' >"$work/pboth.json"
    expect_refusal "params earlier and current spelling" 2 "params.pg: 'matd3.batch_size' and 'batch_size' are both given" -- \
      --config "$work/pboth.json" --out "$work/c"
    # The default archive fits every task: Ant's four feet get a 4-D grid of about 1024 cells.
    "$run" --task ant-4x2 --iterations 1 --init-teams 4 --episode-length 10 --out "$work/ant" >/dev/null 2>&1 ||
      fail "the default archive does not fit ant-4x2"
    grep -q '"cells_per_dim": \[6, 6, 6, 6\]' "$work/ant/archive/archive.json" ||
      fail "ant-4x2's default archive is not 6x6x6x6: $(cat "$work/ant/archive/archive.json")"
    # config.json is valid JSON even for an --out with quotes and backslashes, and reads back.
    odd="$work/odd \"name\" \\ here"
    "$run" "${common[@]}" --iterations 1 --out "$odd" >/dev/null 2>&1 || fail "run in an odd folder name failed"
    "$run" --config "$odd/config.json" --out "$work/again" --iterations 1 >/dev/null 2>&1 ||
      fail "config.json does not read back as a config file: $(cat "$odd/config.json")"
  fi
  ;;

*) echo "unknown group '$group'" >&2; exit 2 ;;
esac

if ((failures)); then
  echo "$group: $failures failure(s)" >&2
  exit 1
fi
echo "$group: all checks passed"
