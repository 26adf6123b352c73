#!/bin/sh
# The layering of docs/architecture.md, checked on every #include "..." of src/*/, include/atdrive/
# and tools/: a file may include headers of the layers its layer may use (table "layers"), the
# public headers belong to the layers of table "public headers", and a private header
# (src/<layer>/*.h) is included from outside its layer only where table "shared private
# headers" says so. The tables are read from docs/architecture.md itself, so that the page and
# the check cannot drift apart. Checking each file's own includes is enough: a header obeys
# the rule too, so nothing reaches a higher layer through one.
# First the check must fail on a copy of the tree with a planted violation; then it must pass
# on the tree, up to the known deviations listed below.
# usage: sh layers.sh ATDRIVE SOURCE_DIR WORK_DIR (ATDRIVE is not used)
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

# Known deviations from the target layering, to be removed as they are fixed: one per line,
# FILE (a shell pattern, relative to the source tree), INCLUDED HEADER, reason. An entry that
# no longer matches any #include fails the test: delete it.
known='
'

# scan ROOT KNOWN: prints every violation in the tree at ROOT as FILE:LINE: reason and
# returns non-zero if there is any.
scan() {
    root=$1
    files=$(cd "$root" && ls include/atdrive/*.h src/*/*.[ch] tools/*.[ch] 2> /dev/null)
    # shellcheck disable=SC2086 # the file names have no blanks
    (cd "$root" && printf '%s\n' "$2" > "$work/known.txt" &&
        awk -v known="$work/known.txt" '
        function trim(s) { gsub(/`/, "", s); gsub(/^[ \t]+|[ \t]+$/, "", s); return s }
        function glob_re(g,   r) {
            r = g; gsub(/\./, "\\.", r); gsub(/\*/, "[^/]*", r); return "^" r "$"
        }
        function fail(where, msg) { print where ": " msg; bad++ }
        BEGIN {
            while ((getline line < known) > 0) {
                if (line ~ /^[ \t]*$/) continue
                split(line, w, " ")
                nk++; kfile[nk] = w[1]; kinc[nk] = w[2]; kused[nk] = 0
            }
        }
        # The tables of docs/architecture.md, each after its marker comment.
        FILENAME ~ /architecture\.md$/ {
            if ($0 ~ /<!-- layers\.sh: /) {
                table = $0; sub(/.*<!-- layers\.sh: /, "", table); sub(/ -->.*/, "", table)
                next
            }
            if (table != "" && $0 !~ /^\|/) { table = ""; next }
            if (table == "" || $0 ~ /^\|[-| ]+\|$/) next
            n = split($0, f, "|")
            a = trim(f[2]); b = trim(f[3]); c = trim(f[4])
            if (a == "layer" || a == "header") next
            if (table == "layers") {
                order[++nl] = a; dir[a] = b
                m = split(c, u, ",")
                for (i = 1; i <= m; i++) may[a, trim(u[i])] = 1
            } else if (table == "public headers") {
                pub[a] = b; npub++
            } else if (table == "shared private headers") {
                shared_layer[a] = b
                m = split(c, u, ",")
                for (i = 1; i <= m; i++) shared[a, trim(u[i])] = 1
            }
            next
        }
        FNR == 1 {
            if (nl == 0 || npub == 0) {
                print "docs/architecture.md: no layer tables found"; exit 2
            }
            file = FILENAME; layer = ""
            if (file ~ /^include\/atdrive\//) {
                h = file; sub(/^include\//, "", h)
                if (!(h in pub)) fail(file, "public header without a layer in docs/architecture.md (table \"public headers\")")
                else layer = pub[h]
            } else {
                for (i = 1; i <= nl; i++) if (index(file, dir[order[i]]) == 1) layer = order[i]
                if (layer == "") fail(file, "in no layer of docs/architecture.md")
            }
        }
        layer != "" && /^[ \t]*#[ \t]*include[ \t]*("|<atdrive\/)/ {
            inc = $0; sub(/^[^"<]*["<]/, "", inc); sub(/[">].*$/, "", inc)
            where = file ":" FNR
            # Which layer the header belongs to, and whether it is private to it.
            hl = ""; private = 0
            if (inc ~ /^atdrive\//) {
                if (!(inc in pub)) { fail(where, "includes " inc ", which has no layer in docs/architecture.md"); next }
                hl = pub[inc]
            } else if (inc !~ /\//) {
                next # beside the including file: its own layer
            } else {
                d = inc; sub(/\/.*/, "", d)
                for (i = 1; i <= nl; i++) if (dir[order[i]] == "src/" d "/") hl = order[i]
                if (hl == "") { fail(where, "includes " inc ", which is in no layer"); next }
                private = 1
            }
            if (hl == layer) next
            why = ""
            if (!((layer, hl) in may)) {
                why = "layer " layer " includes " inc " of layer " hl " (" layer " may include:"
                for (i = 1; i <= nl; i++) if ((layer, order[i]) in may) why = why " " order[i]
                why = why ")"
            } else if (private) {
                ok = 0
                for (s in shared_layer) if (inc ~ glob_re(s) && (s, layer) in shared) ok = 1
                if (!ok) why = "layer " layer " includes " inc ", a private header of layer " hl " (not in table \"shared private headers\")"
            }
            if (why == "") next
            for (k = 1; k <= nk; k++) {
                if (file ~ glob_re(kfile[k]) && inc == kinc[k]) { kused[k] = 1; next }
            }
            fail(where, why)
        }
        END {
            for (k = 1; k <= nk; k++) {
                if (!kused[k]) fail("tests/regression/layers.sh", "known deviation \"" kfile[k] " " kinc[k] "\" no longer occurs: remove it from the list")
            }
            exit bad > 0
        }' docs/architecture.md $files)
}

# 1. A planted violation (the solver including a scenario header; core including a private
# header of the model) must be found, with its file and line.
plant="$work/planted"
mkdir -p "$plant"
(cd "$src" && tar cf - docs/architecture.md include src tools) | (cd "$plant" && tar xf -)
printf '#include "atdrive/scenario.h"\n' >> "$plant/src/solver/fixed_step.c"
line=$(wc -l < "$plant/src/solver/fixed_step.c")
printf '#include "model/coupling.h"\n' >> "$plant/src/core/status.c"
out=$(scan "$plant" "$known")
status=$?
if [ $status -ne 0 ] &&
    printf '%s\n' "$out" | grep -q "^src/solver/fixed_step.c:$line: layer solver includes atdrive/scenario.h of layer model" &&
    printf '%s\n' "$out" | grep -q "^src/core/status.c:[0-9]*: layer core includes model/coupling.h of layer model"; then
    ok
else
    bad "the planted violations were not reported with their lines (status $status):"
    printf '%s\n' "$out" >&2
fi

# 2. The tree itself.
out=$(scan "$src" "$known")
status=$?
if [ $status -eq 0 ]; then
    ok
else
    bad "layering violations (docs/architecture.md, known deviations in $0):"
    printf '%s\n' "$out" >&2
fi
finish
