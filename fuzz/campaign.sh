#!/usr/bin/env bash
# Bounded fuzz campaign: seeds the corpora, builds every target once, then
# fuzzes the targets one after another for SECONDS each (one worker), so the
# whole run takes about 8 x SECONDS. Findings land in fuzz/artifacts/<target>/,
# per-target logs and a summary in fuzz/logs/ (all ignored by git).
#
# Usage (from the repository root): bash fuzz/campaign.sh [SECONDS] [TARGET...]
set -euo pipefail

cd "$(dirname "$0")/.."
export RUSTC_BOOTSTRAP=1

secs="${1:-240}"
shift || true
targets=("$@")
if [ "${#targets[@]}" -eq 0 ]; then
    targets=(asf amc bvh db container entropy_mixed roundtrip packets)
fi

max_len() {
    case "$1" in
        roundtrip) echo 1346 ;;      # 2 setting bytes + 96 frames x 14 channels
        entropy_mixed) echo 2048 ;;
        container) echo 8192 ;;
        packets) echo 8192 ;;        # decode mode: seeds up to ~6.4 KB; round trip at most 1356
        *) echo 0 ;;                 # 0: libFuzzer picks it from the corpus
    esac
}

(cd fuzz && cargo run --release --example seed)
cargo fuzz build -a

mkdir -p fuzz/logs
summary=fuzz/logs/summary.txt
: > "$summary"
for t in "${targets[@]}"; do
    mkdir -p "fuzz/artifacts/$t"
    log="fuzz/logs/$t.log"
    start=$(date +%s)
    # Fork mode with one worker keeps fuzzing past a crash, so one run can
    # collect several distinct findings within the budget.
    cargo fuzz run -a "$t" -- \
        -fork=1 -ignore_crashes=1 -ignore_ooms=1 -ignore_timeouts=1 \
        -max_total_time="$secs" -timeout=10 -rss_limit_mb=2048 \
        -max_len="$(max_len "$t")" \
        -artifact_prefix="fuzz/artifacts/$t/" > "$log" 2>&1 || true
    end=$(date +%s)
    last=$(grep -E '^#[0-9]+: cov' "$log" | tail -1 || true)
    corpus=$(find "fuzz/corpus/$t" -type f | wc -l)
    found=$(find "fuzz/artifacts/$t" -type f | wc -l)
    echo "$t: $((end - start)) s, corpus $corpus files, artifacts $found | $last" \
        | tee -a "$summary"
done
