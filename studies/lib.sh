# Shared by the study scripts (source it from the repository root). A study keeps its runs in one book
# (results/.../evaluations.jsonl): `unpack` writes the book's runs into a scratch folder under runs/, so
# `evaluate_into` skips the runs already done; `pack` puts every run folder back into the book.
unpack() { [ ! -f "$1" ] || alpmbd book unpack "$1" "$2" >/dev/null; }
pack() { alpmbd book pack "$1" "$2"/*/; }
# evaluate_into FOLDER ARGS...: `alpmbd evaluate ARGS... --out FOLDER`, unless FOLDER is already done.
evaluate_into() { local out=$1; shift; [ -f "$out/summary.json" ] || alpmbd evaluate "$@" --quiet --out "$out"; }
# has_record BOOK NAME: whether the book holds record NAME (e.g. a packed training run).
has_record() { [ -f "$1" ] && python -c "import sys; from alpmbd import records; sys.exit(sys.argv[2] not in records.read_book(sys.argv[1]))" "$1" "$2"; }
