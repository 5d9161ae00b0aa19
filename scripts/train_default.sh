#!/usr/bin/env bash
# The default model, data to model card, in one script:
#   generate pairs from ../shared/data/humans under the viewer's conditions -> train fast
#   -> eval on held-out people (density table, orbit and walk flicker, stereo)
#   -> export models/default/model.onnx -> models/default/MODEL_CARD.md
#
# Two disjoint sets of people never train: VAL_SUBJECTS choose the checkpoint,
# TEST_SUBJECTS (at least one MakeHuman person and one anny body) are only evaluated (and
# monitored during training, never used for any choice, so the card can show whether the
# validation people predict them). Both are scored as the card's density table is: each camera
# at 10 k, 30 k, 100 k and 300 k points, model / input per density, the mean over densities
# (a mean of raw ST-LPIPS over the training pairs' validation views moved against the test
# people's: Pearson -0.46 over the previous default's validations). The same script
# makes a modest run on CPU and the full run on a CUDA machine (sizes below); every
# size can be set from the environment, e.g.
#   STEPS=200 SIZE=128 VIEWS=4 scripts/train_default.sh        # quick look
#   TINY=1 OUT=/tmp/m scripts/train_default.sh                  # end-to-end smoke run
#   NPROC=4 scripts/train_default.sh                            # 4 GPUs (torchrun, DDP)
# Re-running resumes: generation resumes its dataset, training resumes its run.
set -euo pipefail
cd "$(dirname "$0")/.."
PL=${PL:-.venv/bin/pointlift}
export ANNY_CACHE_DIR=${ANNY_CACHE_DIR:-$PWD/.cache/anny}  # where make setup and the tests keep anny's model
PY=${PY:-.venv/bin/python}
HUMANS=${POINTLIFT_HUMANS:-../shared/data/humans}
OUT=${OUT:-models/default}
WORK=${WORK:-.cache/train_default}
VAL_SUBJECTS=${VAL_SUBJECTS:-f_middleage_african_tall,m_middleage_caucasian_lean,anny_m_old_asian_heavy}
TEST_SUBJECTS=${TEST_SUBJECTS:-m_young_caucasian_tall,f_young_african_curvy,anny_m_young_african_muscular}
# a 1-SSIM term beside the perceptual loss: 900 steps of it from the shipped model lower 1-SSIM by 2-4 %
# of the input's at every density and orbit flicker by 0.014-0.02, for 0.005-0.016 of ST-LPIPS (bench/loss.py)
LOSS=${LOSS:-stlpips_alex+l1:1+ssim:1}
SEED=${SEED:-0}
# the conditions the viewer meets, per view (data/variation.py): any density from 10 k to 300 k
# points, normals estimated as the viewer does for a file without them, depth-sensor noise, the
# lighting switch; every camera a pair of frames 0.25-2 degrees apart for the temporal loss
VARY=${VARY:---points-range 10000,300000 --estimated-normals 0.3 --noise 0.3 --lit 0.2 --pair-step 2}
# the temporal term (train --temporal W): 600 steps from the shipped default (footprint data, VIEWS=4) at W=3 and
# at W=0.5 end equal on the test people: walk flicker 0.921 / 0.841 at 1 / 2 m for both, orbit 0.884 / 0.838 against
# 0.885 / 0.840, orbit ST-LPIPS 0.642 against 0.641 of the input's; more weight buys nothing measurable. Nor
# does more walking: 150 steps from the fill model on the walking people alone at W=3 left walk flicker at
# 0.923 / 0.861. Its shimmer sits on the stripes' ragged splat edges, which move with the body, so twarp there is
# the output's spatial error moved by the motion: it falls as the reconstruction gets sharper, and a blur after
# the net raises it (0.7 px: 0.923 -> 0.942 at 1 m)
TEMPORAL=${TEMPORAL:-0.5}
# a mesh sample's colour (generate --colors): its texture averaged over its share of the surface, as a
# sensor pixel of that size integrates and as the viewer samples a glTF person (bench/footprint.py);
# "point" reads the texel at the point, which aliases at low densities (bench/limit.py)
COLORS=${COLORS:-footprint}
# the outline term (train --outline W, bench/outline.py): 2000 steps of x10 from the previous default lower
# 1-SSIM by ~0.01 of the input's at every density, orbit flicker 0.905/0.937 -> 0.898/0.918, walk and
# stereo slightly, for 0.012-0.020 of ST-LPIPS at 100k/300k (10k/30k equal); the shipped model's card
OUTLINE=${OUTLINE:-10}
# the shift term (train --shift W, bench/shift.py): the same crop cut off the fast net's 8-px grid must
# give the same image (what a turning camera and each eye see). x10 cost ~0.07 of ST-LPIPS in 900 steps;
# x1 for 1000 steps from the previous default brought stereo at 6 m from 1.027 to 0.979 of the input's
# and orbit flicker 0.868/0.879 -> 0.860/0.866, ST-LPIPS equal or lower at every density (the card)
SHIFT=${SHIFT:-1}
# the share of training crops with their RGB channels in another order (train --recolour P): the
# training people's palette is narrow (suits, denim, skin) and a model trained on it alone darkened
# the red shirt of a walking person it never saw to 1.8x the input's L1
RECOLOUR=${RECOLOUR:-0.5}
# the fast net's design: FastNet keywords as JSON without spaces; empty continues INIT's own design.
# '{"in_ch":4,"hidden":44}' reads the splat code as a fourth input channel (bench/code.py);
# '{"hidden":58,"smooth":1.0}' (nn.arch.FILTER_DESIGN) adds the reconstruction
# filter (bench/smooth.py): a 1 px Gaussian over the pixels the splat code covers, which the ONNX graph leaves
# to the viewer's composite pass (model metadata "filter"). 900 steps of it from the previous default (validation
# chose step 300) brought walk flicker 0.961/0.950 -> 0.884/0.768, orbit 0.869/0.872 -> 0.829/0.756 and stereo
# 0.882/0.899/0.921/0.958 -> 0.869/0.822/0.803/0.788 of the input's, for ST-LPIPS at 10k-100k +0.02. Its
# coverage was first the colour's distance from white, which left the walking person's white suit unfiltered
# (walk 0.904/0.810); on the training people the two coverages differ on 0.12 % of the covered pixels.
# '{"hidden":58,"smooth":1.0,"fill":0.2}' adds the hole fill before the net (splat.fill,
# model metadata "fill"; the viewer runs it in GL before either engine): the gaps a closing of the coverage by 0.2 x the
# splat's edge finds, given pull-push colours. 600 steps of it from the previous default brought ST-LPIPS at 10k-300k
# 0.861/0.793/0.630/0.440 -> 0.861/0.774/0.618/0.427 of the input's, 1-SSIM 0.970/0.957/0.895/0.854 ->
# 0.954/0.941/0.874/0.812, orbit flicker 0.892/0.884 -> 0.882/0.862, walk 0.934/0.871 -> 0.923/0.861; stereo at 6 m
# 0.857 -> 0.894 (1-3 m lower)
# '{"hidden":58,"smooth":0.75,"fill":0.2}': those weights with a narrower filter. bench/smooth
# scored them better at 0.75 px than at 1 px on 14 of 16 figures; 200 steps more at 0.75 px lost on the validation people
# (0.859 against 0.839 at step 0), so the shipped weights are step 0: ST-LPIPS 0.855/0.762/0.593/0.393, 1-SSIM
# 0.956/0.941/0.870/0.797, orbit 0.885/0.860, walk 0.923/0.849, stereo 0.935/0.957/0.944/0.872
# '{"hidden":57,"smooth":0.75,"fill":0.2}': one MLP unit fewer, so that the net and its
# filter are 0.798 GMAC at 720², within the fast net's 0.8 (58 units made 0.801); --init keeps the 57 units with the
# largest output weights (FastNet.adopt). Validation scored that start as the 58 units (0.839), and 200 steps more
# lost again (0.864), so the shipped weights are step 0
# '{"hidden":57,"smooth":[[1,0.75],[2,0.5]],"fill":0.2}' (the shipped model's design): the filter's sigma by the person's
# distance (model_meta.filter_sigma): 1 m needs 0.75 px for flicker, from 2 m on 0.5 px scores better (bench/smooth per
# depth). Validation people ST-LPIPS 0.912/0.817/0.804/0.675 -> 0.898/0.795/0.758/0.623, the test people
# 0.855/0.763/0.593/0.393 -> 0.850/0.751/0.565/0.372, the walking person at 2 m 1.62 -> 1.06; orbit flicker at 2 m
# 0.860 -> 0.892, walk 0.849 -> 0.871. 200 steps more lost on validation (0.826 against 0.795), so step 0 ships
ARCH_KWARGS=${ARCH_KWARGS:-}
# the splat pass's parameters over the SplatParams defaults (a JSON file or a model), empty for the
# defaults; the model's metadata carries them to the viewer
SPLAT=${SPLAT:-}
SPLAT_ARG=${SPLAT:+--splat $SPLAT}
# weights to start from: a model of the same arch (the previous default) or none
INIT=${INIT-models/default/model.onnx}
WALKER=${WALKER:-$HUMANS/animated/cesiumman/CesiumMan.glb}
# walking people that train beside the shared ones (`pointlift human --animate walk`, seeds
# 0..WALKERS-1): the shared people stand still, so without them no training pair shows a body
# moving; each camera sees its walker at its own phase and a second frame 1/72 s later
WALKERS=${WALKERS:-6}
WALK_DT=${WALK_DT:-0.0139}
# the times the walk cameras pose their walker at: one cycle of `pointlift human`'s 1.2 s walk clip
WALK_TIME=${WALK_TIME:-0,1.2}

if $PY -c 'import torch,sys; sys.exit(0 if torch.cuda.is_available() else 1)'; then
  HW=cuda; : "${SIZE:=720}" "${VIEWS:=500}" "${EVAL_VIEWS:=16}" "${STEPS:=60000}" "${BATCH:=16}" "${CROP:=256}" "${LR:=5e-4}" "${VAL_VIEWS:=96}"
else
  # two one-thread gloo processes of batch 4 (global batch 8) train ~25 % faster than one
  # process on two threads; validation every 1000 steps keeps its share of the time small
  HW=cpu;  : "${SIZE:=720}" "${VIEWS:=16}" "${EVAL_VIEWS:=4}" "${STEPS:=6000}" "${BATCH:=4}" "${CROP:=128}" "${LR:=5e-4}" \
             "${NPROC:=$(( $(nproc) >= 2 ? 2 : 1 ))}" "${SAVE_EVERY:=1000}" \
             "${EVAL_CAP:=48}" \
             "${VAL_VIEWS:=32}"  # views scored per eval set (density: twice) and per validation: ST-LPIPS of a 720² view takes seconds
fi
if [ "${TINY:-0}" = 1 ]; then  # a few minutes end to end: proves the pipeline, not the model
  SIZE=64 VIEWS=1 EVAL_VIEWS=1 STEPS=4 BATCH=2 CROP=32 NPROC=1 SAVE_EVERY=1 WALKERS=1 WALK_VIEWS=1 VAL_VIEWS=4
  TEST_SUBJECTS=m_young_caucasian_tall,anny_m_young_african_muscular
  VAL_SUBJECTS=f_old_caucasian_slim,anny_child
  SUBJECTS=${SUBJECTS:-"$HUMANS/makehuman/f_old_caucasian_slim $HUMANS/makehuman/f_young_asian $HUMANS/makehuman/m_young_caucasian_tall $HUMANS/anny/anny_child.glb $HUMANS/anny/anny_f_young_caucasian.glb $HUMANS/anny/anny_m_young_african_muscular.glb"}
fi
# all MakeHuman people (folders) and all anny bodies (.glb)
SUBJECTS=${SUBJECTS:-"$(ls -d "$HUMANS"/makehuman/*/ | sed 's:/$::' | tr '\n' ' ') $(ls "$HUMANS"/anny/*.glb | tr '\n' ' ')"}
: "${ORBIT_FRAMES:=$([ "${TINY:-0}" = 1 ] && echo 2 || echo 12)}"
STILL=$WORK/pairs_${SIZE}_${VIEWS}
: "${WALK_VIEWS:=$(( VIEWS / 2 > 0 ? VIEWS / 2 : 1 ))}"  # cameras per depth and walker
WALKING=$WORK/walk_${SIZE}_${WALK_VIEWS}_${WALKERS}
DATA=$STILL
# the joined set is named by both parts, so another walker share never resumes into this one
[ "$WALKERS" -gt 0 ] && DATA=$WORK/pairs_${SIZE}_${VIEWS}_walk${WALKERS}x${WALK_VIEWS}
EV=$WORK/eval_${SIZE}_${EVAL_VIEWS}
RUN=$WORK/run_fast_${SIZE}_${STEPS}
SAVE_EVERY=${SAVE_EVERY:-$(( STEPS / 20 > 0 ? STEPS / 20 : 1 ))}
mkdir -p "$WORK" "$OUT"
T0=$(date +%s)
subject_path() { case $1 in anny_*) echo "$HUMANS/anny/$1.glb" ;; *) echo "$HUMANS/makehuman/$1" ;; esac; }
paths_of() { for n in ${1//,/ }; do subject_path "$n"; done | tr '\n' ' '; }
TEST_PATHS=$(paths_of "$TEST_SUBJECTS")
VAL_PATHS=$(paths_of "$VAL_SUBJECTS")
run() { echo "+ $*"; "$@"; }

# one GL context per core, at most 8 (the files are the same for any count: tests/test_generate.py)
: "${GEN_WORKERS:=$(( $(nproc) < 8 ? $(nproc) : 8 ))}"
# 1. pairs (resumes; byte-identical for the same arguments); the test people are in them only to
#    be monitored during training (never trained on, never used for a choice)
GEN="$PL generate $SUBJECTS --out $STILL --views-per-depth $VIEWS --size $SIZE --seed $SEED --workers $GEN_WORKERS $VARY --colors $COLORS $SPLAT_ARG"
run $GEN
if [ "$WALKERS" -gt 0 ]; then
  mkdir -p "$WORK/walkers"
  WALKER_PATHS=""
  for s in $(seq 0 $((WALKERS - 1))); do
    w=$WORK/walkers/walker$s.glb
    [ -f "$w" ] || run $PL human --seed "$s" --animate walk --out "$w"
    WALKER_PATHS="$WALKER_PATHS $w"
  done
  # every camera poses its walker at its own time: the workers pose one time each
  GEN_WALK="$PL generate$WALKER_PATHS --out $WALKING --views-per-depth $WALK_VIEWS --size $SIZE --seed $SEED --workers $GEN_WORKERS $VARY --frame-dt $WALK_DT --time-range $WALK_TIME --colors $COLORS $SPLAT_ARG"
  run $GEN_WALK
  run $PL join "$STILL" "$WALKING" --out "$DATA"
  GEN="$GEN
$GEN_WALK
$PL join $STILL $WALKING --out $DATA"
fi
# split by person: DATA.trainval (training + validation people) and DATA.test (test people);
# both are manifests over the same PNGs (symlinked), so nothing is rendered twice
SPLIT="$PL split $DATA --test $TEST_SUBJECTS"
run $SPLIT
# evaluation sets of the test people, other cameras (seed + 1): every camera at four densities;
# orbits at 1 and 2 m turning 0.5 degrees a frame; a walking person seen by a still camera at
# 72 Hz; stereo pairs 63 mm apart; and the validation people's cameras at the same four densities
ES=$((SEED + 1))
DENSITY_LEVELS=${DENSITY_LEVELS:-10000,30000,100000,300000}
LEVELS="--points-levels $DENSITY_LEVELS --colors $COLORS"
GEN_EVAL=(
  "$PL generate $TEST_PATHS --out $EV/density --views-per-depth $EVAL_VIEWS --size $SIZE --seed $ES $LEVELS --workers $GEN_WORKERS $SPLAT_ARG"
  "$PL generate $VAL_PATHS --out $EV/val-density --views-per-depth $EVAL_VIEWS --size $SIZE --seed $ES $LEVELS --workers $GEN_WORKERS $SPLAT_ARG"
  "$PL generate $TEST_PATHS --out $EV/orbit --views-per-depth $ORBIT_FRAMES --depths 1,2 --size $SIZE --seed $ES --orbit 0.5 --colors $COLORS $SPLAT_ARG"
  "$PL generate $WALKER --out $EV/walk --views-per-depth $ORBIT_FRAMES --depths 1,2 --size $SIZE --seed $ES --orbit 0 --frame-dt 0.0139 --colors $COLORS $SPLAT_ARG"
  "$PL generate $TEST_PATHS --out $EV/stereo --views-per-depth $EVAL_VIEWS --size $SIZE --seed $ES --stereo 0.063 --colors $COLORS $SPLAT_ARG"
)
for g in "${GEN_EVAL[@]}"; do run $g; done
T1=$(date +%s)

# 2. train (resumes an existing run); starts from INIT's weights when given
TRAIN_ARGS="$DATA --out $RUN --arch fast --loss $LOSS --steps $STEPS --batch $BATCH --crop $CROP --lr $LR --val-subjects $VAL_SUBJECTS --val-data $EV/val-density --monitor-subjects $TEST_SUBJECTS --monitor-data $EV/density --val-views $VAL_VIEWS --temporal $TEMPORAL --outline $OUTLINE --shift $SHIFT --recolour $RECOLOUR --save-every $SAVE_EVERY --seed $SEED"
[ -n "$ARCH_KWARGS" ] && TRAIN_ARGS="$TRAIN_ARGS --arch-kwargs $ARCH_KWARGS"
[ -n "$INIT" ] && TRAIN_ARGS="$TRAIN_ARGS --init $INIT"
[ -f "$RUN/last.pt" ] && TRAIN_ARGS="$TRAIN_ARGS --resume"
if [ "${NPROC:-1}" -gt 1 ]; then
  TRAIN="$PY -m torch.distributed.run --standalone --nproc_per_node $NPROC -m pointlift.cli train $TRAIN_ARGS"
else
  TRAIN="$PL train $TRAIN_ARGS"
fi
run $TRAIN
T2=$(date +%s)

# 3. export, evaluate the shipped ONNX on the test people (the density table goes into the
#    model's metadata), 4. export again with those figures
EXPORT="$PL export $RUN --out $OUT/model.onnx"
run $EXPORT
EVALS=(
  "$PL eval $EV/density --model $OUT/model.onnx --out $RUN --no-progress ${EVAL_CAP:+--views $((EVAL_CAP * 2))}"
  "$PL eval $EV/orbit --model $OUT/model.onnx --out $RUN/eval-orbit --no-progress"
  "$PL eval $EV/walk --model $OUT/model.onnx --out $RUN/eval-walk --no-progress"
  "$PL eval $EV/stereo --model $OUT/model.onnx --out $RUN/eval-stereo --no-progress ${EVAL_CAP:+--views $EVAL_CAP}"
)
for e in "${EVALS[@]}"; do echo "+ $e"; $e >/dev/null; done
run $EXPORT
# the eval pictures stay in $RUN: they show the test people, whose renders are never shipped
cp "$RUN/loss.png" "$OUT/loss.png"
T3=$(date +%s)

# 5. model card
GEN="$GEN" SPLIT="$SPLIT" GEN_EVAL="$(printf '%s\n' "${GEN_EVAL[@]}")" TRAIN="$TRAIN" EVAL="$(printf '%s\n' "${EVALS[@]}")" EXPORT="$EXPORT" INIT="$INIT" RUN="$RUN" OUT="$OUT" DATA="$DATA" HW="$HW" \
HUMANS="$HUMANS" WORK="$WORK" VARY="$VARY" COLORS="$COLORS" WALKERS="$WALKERS" WALK_DT="$WALK_DT" \
T_GEN=$((T1 - T0)) T_TRAIN=$((T2 - T1)) T_EVAL=$((T3 - T2)) $PY - <<'EOF'
import json, os, re
from pathlib import Path
from pointlift.atomic import atomic_write
from pointlift.data.manifest import Manifest
e = os.environ
run, out = Path(e["RUN"]), Path(e["OUT"])
info = json.loads((run / "run.json").read_text())
# a run stopped early (Ctrl-C saves it) says so: steps done of those planned
steps_done = f"{info['step']} steps" if info["step"] == info["steps"] else f"{info['step']} of {info['steps']} planned steps"
from pointlift.model_meta import read_metadata
shipped = read_metadata(out / "model.onnx")
layout = shipped["layout"]
fill = ""
if shipped.get("fill"):  # the hole fill the viewer runs before the network (splat.fill)
    fill = (
        f"Before the network, each input's gaps are filled (`pointlift.fill`: a closing of the coverage by "
        f"{shipped['fill']['close']} × the splat's edge in pixels finds them, pull-push gives them the colours "
        "around them; src/pointlift/splat/fill.py, in the viewer web/src/nn/fill.ts), in training as in the viewer; "
        "the figures below score the raw input as drawn, before the fill.\n\n"
    )
man = Manifest.load(e["DATA"] + ".trainval")
ev = json.loads((run / "eval.json").read_text())


DEFAULTS = {"HUMANS": "../shared/data/humans", "WORK": ".cache/train_default", "OUT": "models/default"}


def shell_quoted(command: str) -> str:
    """The command as one pastes it into a shell: the design's JSON in single quotes (bash would brace-expand it)."""
    return re.sub(r"--arch-kwargs (\S+)", r"--arch-kwargs '\1'", command)


def portable(text: str) -> str:
    """Paths as any checkout sees them: the data root as $HUMANS, the work folder as $WORK, an
    output folder outside the repository as $OUT; then the header's `VAR=$VAR` as the defaults."""
    names = ["HUMANS", "WORK"] + ([] if Path(e["OUT"]).resolve().is_relative_to(Path.cwd()) else ["OUT"])
    for name in names:
        for form in (str(Path(e[name]).resolve()), e[name].rstrip("/")):
            text = text.replace(form, f"${name}")
    for name, default in DEFAULTS.items():
        text = text.replace(f"`{name}=${name}`", f"`{name}={default}`")
    return text


def load_eval(name: str) -> dict:
    path = run / name / "eval.json" if name else run / "eval.json"
    return json.loads(path.read_text())


def verdict(value: float, limit: float) -> str:
    if value != value:  # NaN: nothing moved between the frames (e.g. a hold in the animation)
        return "–"
    return "yes" if value <= limit else "**no**"


motion = {k: load_eval(f"eval-{k}") for k in ("orbit", "walk", "stereo")}
rows = []
# the issue's acceptance points, each with its measured figure
for label, st_max, ss_max in (("10k", 0.5, 0.85), ("30k", 0.5, 0.85), ("100k", 0.7, None), ("300k", 1.0, None)):
    blk = ev.get("density", {}).get(label)
    if not blk:
        continue
    st = blk["ratio"]["stlpips_alex"]
    ss = blk["ratio"]["ssim"]
    rows.append(f"| {label} points: ST-LPIPS model / input | {st:.3f}× | ≤ {st_max}× | {verdict(st, st_max)} |")
    if ss_max:
        rows.append(f"| {label} points: 1−SSIM model / input | {ss:.3f}× | ≤ {ss_max}× | {verdict(ss, ss_max)} |")
for name, what in (("orbit", "orbit 0.5°/frame"), ("walk", "walking person, still camera")):
    for depth in ("1m", "2m"):
        blk = motion[name].get("temporal", {}).get(depth)
        if blk:
            f = blk["flicker"]
            rows.append(f"| flicker, {what}, {depth} | {f:.3f} | ≤ 0.9 | {verdict(f, 0.9)} |")
for depth, blk in motion["stereo"].get("stereo", {}).items():
    rows.append(f"| stereo, {depth}: output / input | {blk['ratio']:.3f} | ≤ 1.0 | {verdict(blk['ratio'], 1.0)} |")
acceptance = "\n".join(["| figure | measured | target | met |", "|---|---|---|---|", *rows])

# does validation predict the test people? both scores at every validation step
import csv

from pointlift.validation import ratio_curve

with open(run / "log.csv", newline="") as f:
    rows = list(csv.DictReader(f))
val_curve, mon_curve = dict(ratio_curve(rows, info, "val")), dict(ratio_curve(rows, info, "monitor"))
both = [(s, val_curve[s], mon_curve[s]) for s in val_curve if s in mon_curve]
curve = ""
if both:
    pick = both if len(both) <= 8 else [both[round(i * (len(both) - 1) / 7)] for i in range(8)]
    lines = ["| step | validation / input | test people / input |", "|---|---|---|"]
    lines += [f"| {s} | {v:.3f}× | {m:.3f}× |" for s, v, m in pick]
    if len(both) >= 3:
        import numpy as np

        v, m = np.array([b[1] for b in both]), np.array([b[2] for b in both])
        lines += ["", f"Pearson correlation of the two over all {len(both)} validations: {np.corrcoef(v, m)[0, 1]:.2f}."]
    curve = "\n".join(lines)

walking = ""
if int(e["WALKERS"]):
    walking = (
        f"- walking people: {e['WALKERS']} made by `pointlift human --animate walk` (seeds 0–{int(e['WALKERS']) - 1}), "
        f"each camera at its own phase of the walk and a second frame {e['WALK_DT']} s later "
        f"(`--time-range 0,1.2 --frame-dt {e['WALK_DT']}`); training only\n"
    )

side = man.splat.get('patch', 4)
bent = f", bent over each point's curvature on {side} x {side} patches" if man.splat.get("bend") else ""
bent += f", their depth domed (`SplatParams.dome` {man.splat['dome']})" if man.splat.get("dome") else ""
card = f"""# pointlift default model (`model.onnx`)

Architecture **{info['arch']}** ({info['params']:,} parameters, stride {info.get('stride', 8)}), input {layout}, output RGB in [0, 1],
trained by `pointlift train` on splat/target pairs rendered by `pointlift generate` with the project's splat shader,
under the conditions the viewer meets: any density from 10 k to 300 k points, estimated or true normals,
depth-sensor noise, lighting on or off, and pairs of nearby frames for a temporal loss.

{fill}## Acceptance on held-out people ({', '.join(ev['subjects'])}; onnxruntime)

{acceptance}

ST-LPIPS is the shift-tolerant LPIPS of `stlpips-pytorch` (BAPPS-trained trunks), not ImageNet LPIPS.
Every figure is model / raw input on the same views in one run; flicker is twarp(output) / twarp(input) with
twarp(x) = mean over the person of |(x_t − x_t−1) − (g_t − g_t−1)|, g the target (stereo: the two eyes as the frames).

## Every density ({ev['views']} views: each camera at 10 k, 30 k, 100 k and 300 k points)

{(run / 'eval.md').read_text()}
## Orbit (camera turning 0.5° per frame at 1 and 2 m, 100 k points)

{(run / 'eval-orbit' / 'eval.md').read_text()}
## Walking person (CesiumMan, a still camera at 72 Hz)

{(run / 'eval-walk' / 'eval.md').read_text()}
## Stereo (two eyes 63 mm apart)

{(run / 'eval-stereo' / 'eval.md').read_text()}
The input | output | target grids and the frame strips (`grid.png`, `strip.png`) are in `{run}` and its
`eval-*` folders (not shipped: they show the test people).

## Does validation predict the test people?

The test people are scored at every validation too (never used for any choice) so that this can be seen.
Both on cameras of their own, each at 10 k, 30 k, 100 k and 300 k points: ST-LPIPS model / input per density,
the mean over the four (`pointlift.validation.density_ratio`):

{curve or '(no monitored validations in this run)'}

## Data
- dataset: `{e['DATA']}` — {len(man.views)} views at {man.size[0]}×{man.size[1]}, depths {sorted({v.depth for v in man.views})} m, seed {man.seed}
- per view (data/variation.py): `{e['VARY']}`; mesh sample colours: {e['COLORS']} (`generate --colors`)
{walking}- subjects ({len(man.subjects)}): {', '.join(s.name for s in man.subjects)}
- training subjects: {', '.join(info['train_subjects'])}
- validation (checkpoint choice): {', '.join(info['val_subjects'])}
- test (evaluation and monitoring only, never trained on or used for a choice): {', '.join(ev['subjects'])}
- input density: {json.dumps(man.input_points)}; splats drawn as {man.splat.get('shape', 'square')}s{bent} (all splat parameters are in the model metadata, `pointlift.splat`)
- sources and licences: see ../shared/data/humans/README.md (CC0 / CC-BY); the pairs themselves are not shipped

## Training
- loss `{info['loss']}` + temporal term × {info['config'].get('temporal', 0)} + outline term × {info['config'].get('outline', 0)} + shift term × {info['config'].get('shift', 0)}; {info['config'].get('recolour', 0):.0%} of the crops with their RGB channels in another order; Adam lr {info['lr']} ({info['config'].get('schedule', 'constant')} schedule), batch {info['batch']} × {info['world_size']} process(es), crops {info['crop']} px
- started from: {info.get('init') or 'random weights'}
- {steps_done} ({info['epochs'] * info['step'] / info['steps']:.2f} epochs over {info['train_views']} training views; {info['status']}); best validation step {info['best_step']} (ST-LPIPS {info['best_val']:.3f}× the input's, mean over densities)
- hardware: {info['hardware']} ({e['HW']})
- wall time: generation {int(e['T_GEN'])} s, training {int(e['T_TRAIN'])} s (this invocation; {info['wall_s']:.0f} s of training steps in total), evaluation + export {int(e['T_EVAL'])} s

## Exact commands
From the repository root, with `HUMANS=$HUMANS` (the data root), `WORK=$WORK` and `OUT=$OUT`
(the script's defaults), or all in one: `scripts/train_default.sh`
```
{e['GEN']}
{e['SPLIT']}
{e['GEN_EVAL']}
{shell_quoted(e['TRAIN'])}
{e['EXPORT']}
{e['EVAL']}
{e['EXPORT']}
```
(all from `scripts/train_default.sh`; torch {info['torch']})
"""
atomic_write(out / "MODEL_CARD.md", portable(card))
print(f"wrote {out}/model.onnx and {out}/MODEL_CARD.md")
EOF
