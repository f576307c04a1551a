#!/usr/bin/env bash
# GPU readiness of tabletop-toolkit, in at most ~8 minutes on one GPU. Installs and downloads nothing:
# it needs the project installed with its extras (torch with CUDA; open3d, the `cuda` extra, for fusion).
#
#   bash benchmarks/gpu_check.sh            (PYTHON=/path/to/python to pick the interpreter; default .venv or python)
#
# One line per check: name, PASS/FAIL, seconds, detail. Exit 0 if every check passed, 1 if one failed,
# 2 (after ONE line) when no CUDA device is visible.
#   cuda        torch sees a CUDA device
#   neighbours  CUDA torch neighbour ops (knn, ball query, interpolation) and the model forward vs the CPU kd-tree ones
#   amp         a few AMP training steps on CUDA (bf16 and fp16 with the grad scaler): finite, loss falls
#   ddp         `tabletop train` under single-GPU torchrun (nccl), one epoch, checkpoint written
#   fusion      one generated scene with fusion.device=CUDA:0 against the same with CPU:0 (points, labels)
set -u
cd "$(dirname "$0")/.."
if [ -z "${PYTHON:-}" ]; then
  if [ -x .venv/bin/python ]; then PYTHON=.venv/bin/python; else PYTHON=python; fi
fi
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-4}"
B=benchmarks/bench_train_gpu.py
"$PYTHON" "$B" cuda
rc=$?
if [ "$rc" -ne 0 ]; then exit 2; fi
WORK="$(mktemp -d "${TMPDIR:-/tmp}/gpu_check.XXXXXX")"
trap 'rm -rf "$WORK"' EXIT
fail=0
run() {
  timeout "$1" "${@:2}"
  local rc=$?
  if [ "$rc" -ne 0 ]; then fail=1; fi
  if [ "$rc" -eq 124 ]; then echo "timed out after $1 s: ${*:2}"; fi
}
now_ms() { echo $(( $(date +%s%N) / 1000000 )); }
secs() { local d=$(( $(now_ms) - $1 )); printf '%d.%02d' $(( d / 1000 )) $(( d % 1000 / 10 )); }

run 120 "$PYTHON" "$B" neighbours
"$PYTHON" "$B" scenes "$WORK/scenes" || fail=1
run 150 "$PYTHON" "$B" amp "$WORK/scenes"

t0=$(now_ms)
if timeout 150 "$PYTHON" -m torch.distributed.run --standalone --nproc_per_node=1 -m toolkit train \
    --config training/configs/smoke.yaml "data.train=[$WORK/scenes]" "data.val=[$WORK/scenes]" \
    train.device=cuda train.epochs=1 train.log_every=0 --out "$WORK/ddp" > "$WORK/ddp.log" 2>&1 \
    && [ -f "$WORK/ddp/checkpoints/last.pt" ]; then
  printf 'ddp         PASS %7ss  %s\n' "$(secs "$t0")" "$(tail -1 "$WORK/ddp.log")"
else
  printf 'ddp         FAIL %7ss  %s\n' "$(secs "$t0")" "$(tail -3 "$WORK/ddp.log" | tr '\n' ' ')"
  fail=1
fi

t0=$(now_ms)
GEN="--preset vanilla --num-scenes 1 --seed 5 --quiet sensor.width=424 sensor.height=240 sensor.num_views=6 physics.collision=convex"
if timeout 120 "$PYTHON" -m toolkit generate --out "$WORK/fuse_cpu" $GEN fusion.device=CPU:0 > "$WORK/fuse.log" 2>&1 \
   && timeout 120 "$PYTHON" -m toolkit generate --out "$WORK/fuse_cuda" $GEN fusion.device=CUDA:0 >> "$WORK/fuse.log" 2>&1; then
  run 60 "$PYTHON" "$B" fusion "$WORK/fuse_cpu" "$WORK/fuse_cuda"
else
  printf 'fusion      FAIL %7ss  %s\n' "$(secs "$t0")" "$(tail -2 "$WORK/fuse.log" | tr '\n' ' ')"
  fail=1
fi
exit $fail
