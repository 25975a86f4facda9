# Shared by the study scripts (source it from the repository root). A study keeps its runs in one book
# (results/.../evaluations.jsonl): `unpack` writes the book's runs into a scratch folder under runs/, so
# `evaluate_into` skips the runs already done; `pack` puts every finished run folder back into the book.
unpack() { [ ! -f "$1" ] || alpmbd book unpack "$1" "$2" >/dev/null; }
pack() {  # only finished runs (a summary.json): an interrupted one stays a folder, to resume
  local done=() d
  for d in "$2"/*/; do [ -f "$d/summary.json" ] && done+=("$d"); done
  [ ${#done[@]} -eq 0 ] || alpmbd book pack "$1" "${done[@]}"
}
# evaluate_into FOLDER ARGS...: `alpmbd evaluate ARGS... --out FOLDER`, unless FOLDER is already done.
evaluate_into() { local out=$1; shift; [ -f "$out/summary.json" ] || alpmbd evaluate "$@" --quiet --out "$out"; }
# has_record BOOK NAME: whether the book holds record NAME (e.g. a packed training run).
has_record() { [ -f "$1" ] && python -c "import sys; from alpmbd import records; sys.exit(sys.argv[2] not in records.read_book(sys.argv[1]))" "$1" "$2"; }
# Traffic's training books: rounds 1-2 in traffic.jsonl, from round 3 on in traffic-2.jsonl (one book stays under 2 MiB).
TRAFFIC_RUNS=results/training/traffic-2.jsonl
# training_ref RUN: BOOK#RUN of the traffic training run RUN, in whichever book holds it (a new run: TRAFFIC_RUNS).
training_ref() {
  local b
  for b in results/training/traffic.jsonl $TRAFFIC_RUNS; do has_record $b $1 && { echo "$b#$1"; return; }; done
  echo "$TRAFFIC_RUNS#$1"
}
