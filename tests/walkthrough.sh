# A newcomer's first hour, as README.md and docs/cli.md tell it, with the installed tools of a fresh virtual
# environment: tests/test_install.py runs this file with bash, as `bash walkthrough.sh BIN_DIR WORK_DIR LOG`,
# and then with zsh (macOS's default shell) in the same WORK_DIR as `zsh walkthrough.sh BIN_DIR WORK_DIR LOG2
# words`. Each step asserts the message or the file a user would look for; the first failure prints the step and
# what the tool said. Every tool command's words are appended to LOG (one line each); with `words` the commands
# are recorded, not run, so the test can check that zsh hands every tool the very words bash does (the tools
# then behave alike). Written in the common subset of bash and zsh: every variable quoted (zsh does not split
# words), bracketed values quoted as the docs quote them.
set -eu
BIN=$1
WORK=$2
LOG=${3:-}
MODE=${4:-run}
mkdir -p "$WORK"
cd "$WORK"
STEP=start

fail() {
    echo "walkthrough ($STEP): $*" >&2
    echo "--- stdout:" >&2
    tail -n 20 out.txt >&2 || true
    echo "--- stderr:" >&2
    tail -n 20 err.txt >&2 || true
    exit 1
}
# record CMD...: CMD's words, one line, appended to LOG; status 1 in the words mode (do not run it)
record() {
    if [ -n "$LOG" ]; then
        printf '<%s>' "$@" >>"$LOG"
        echo >>"$LOG"
    fi
    if [ "$MODE" = words ]; then return 1; fi
}
# ok CMD...: the command succeeds
ok() {
    if ! record "$@"; then return 0; fi
    "$@" >out.txt 2>err.txt || fail "failed: $*"
}
# refused CMD...: the command fails with one line on stderr that starts with "error: " (no traceback)
refused() {
    if ! record "$@"; then return 0; fi
    if "$@" >out.txt 2>err.txt; then fail "should have failed: $*"; fi
    [ "$(grep -c '^error: ' err.txt)" = 1 ] || fail "not one error line: $*"
    if grep -q 'Traceback' err.txt; then fail "a traceback: $*"; fi
}
# says FILE TEXT: FILE holds TEXT (fixed string)
says() {
    if [ "$MODE" = words ]; then return 0; fi
    grep -qF -- "$2" "$1" || fail "'$2' not in $1"
}

STEP="1. install: every tool, --version, python -m learch_torch"
ok "$BIN/learch-train" --version
says out.txt "learch-train (learch-torch) "
ok "$BIN/python" -m learch_torch --version
says out.txt "learch-torch "
ok "$BIN/python" -m learch_torch
for tool in learch-train learch-predict learch-evaluate learch-distill learch-make-data learch-plan-arm \
    learch-plan-footsteps learch-train-iohc; do
    says out.txt "$tool"
    [ -x "$BIN/$tool" ] || fail "$tool is not installed in $BIN"
done

STEP="2. own data in the documented format, written by learch-make-data"
ok "$BIN/learch-make-data" navigation --out data --size 16 --train 2 --val 1 --test 0
IMAGE=$(ls data/val/*.png | head -n 1)

STEP="3. --help describes every key; typos get the closest names and advice that works"
ok "$BIN/learch-train" --help
says out.txt "trainer.iterations"
refused "$BIN/learch-train" trainer.iteratons=5
says err.txt "did you mean trainer.iterations"
refused "$BIN/learch-train" --hepl
says err.txt "unknown option --hepl (did you mean --help?)"
if grep -q 'search path' err.txt; then fail "Hydra's config search path printed"; fi

STEP="4. a failed start leaves no run folder behind"
refused "$BIN/learch-train" task.data.root=data 'task.sigmas=[-1]' hydra.run.dir=failed
[ ! -e failed ] || fail "the failed run left failed/ behind"

STEP="5. train on the data; best.pt, last.pt and the run's config"
ok "$BIN/learch-train" task.data.root=data trainer.iterations=2 regressor.members=1 regressor.hidden=2 \
    regressor.steps=5 trainer.threads=1 logger=none hydra.run.dir=run
[ -f run/checkpoints/best.pt ] && [ -f run/checkpoints/last.pt ] || fail "no checkpoints in run/checkpoints"

STEP="6. resume with the checkpoint's own config; a conflicting override is named with both values"
ok "$BIN/learch-train" trainer.resume=true hydra.run.dir=run trainer.iterations=3
says err.txt "after iteration 2"
refused "$BIN/learch-train" trainer.resume=true hydra.run.dir=run trainer.iterations=4 regressor.hidden=8
says err.txt "regressor.hidden is 2 in the checkpoint, 8 on the command line"

STEP="7. predict with bracketed values, quoted as the docs write them"
ok "$BIN/learch-predict" checkpoint=run/checkpoints/best.pt "image=$IMAGE" 'start=[1,1]' 'goal=[14,14]' \
    out_dir=predicted
says out.txt "wrote predicted/prediction.json"
says predicted/prediction.json '"cost": '
[ -n "$(ls predicted/*.png)" ] || fail "learch-predict wrote no picture"
refused "$BIN/learch-predict" checkpoint=run/checkpoints/best.pt "image=$IMAGE" 'start=(1,1)' 'goal=[14,14]'
says err.txt "write start=[1,1]"

STEP="8. an image at another scale than training's gets a note"
ok "$BIN/python" -c "import cv2, sys; im = cv2.imread(sys.argv[1]); cv2.imwrite('big.png', cv2.resize(im, (64, 64)))" \
    "$IMAGE"
ok "$BIN/learch-predict" checkpoint=run/checkpoints/best.pt image=big.png 'start=[1,1]' 'goal=[60,60]' out_dir=big
says err.txt "note: big.png is 64x64 pixels, 4 times the side of the training images (16x16)"

STEP="9. evaluate: a missing split names the ones that exist; pictures=true draws demonstrated vs learned"
refused "$BIN/learch-evaluate" checkpoint=run/checkpoints/best.pt
says err.txt "has no test/ folder (split=test); its splits: train, val: give split=val"
ok "$BIN/learch-evaluate" checkpoint=run/checkpoints/best.pt split=val pictures=true
says out.txt '"split": "val"'
says out.txt '"baseline_uniform": '
says err.txt "pictures (demonstrated vs learned plan) in"
[ -n "$(ls run/pictures/val/*.png)" ] || fail "learch-evaluate pictures=true drew nothing in run/pictures/val"

STEP="10. another task's data is named as such"
ok "$BIN/learch-make-data" footstep --out steps --train 1 --val 1 --test 0 --length 1.2 --width 0.8 --sequences 1
refused "$BIN/learch-evaluate" checkpoint=run/checkpoints/best.pt task.data.root=steps split=val
says err.txt "is a navigation model; the data under"
says err.txt "is footstep data"

STEP="11. a demonstration written as (x, y) is refused with the advice to swap"
mkdir -p swapped/train swapped/val
cp data/train/*.png swapped/train/
cp data/val/*.png swapped/val/
for png in swapped/train/*.png swapped/val/*.png; do
    echo '{"paths": [[[0, 0], [1, 1], [20, 2]]]}' >"${png%.png}.json"
done
ok "$BIN/python" -c "import cv2; im = cv2.imread('$IMAGE'); [cv2.imwrite(p, cv2.resize(im, (30, 16))) for p in __import__('glob').glob('swapped/*/*.png')]"
refused "$BIN/learch-train" task.data.root=swapped trainer.iterations=1 logger=none hydra.run.dir=swapped_run
says err.txt "swap"
[ ! -e swapped_run ] || fail "the refused run left swapped_run/ behind"

STEP=done
echo "walkthrough: every step passed"
