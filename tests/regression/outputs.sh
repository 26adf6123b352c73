#!/bin/sh
# Outputs and inputs at their edges, through the CLI: writes that fail (a file-size limit,
# a full device) must fail the command, name the path and the reason and leave nothing; an
# output path that is a FIFO, a device or a symbolic link is refused and left as it is;
# `plot` input is bounded (/dev/zero, a FIFO nobody writes to, a header of 1e6 columns, a
# binary file); `paper` refuses colliding scenario names; text from files reaches the
# terminal escaped and PLplot as valid UTF-8; files follow the umask; a plot whose range a
# double cannot span is refused; `run` writes the columns and rows asked for (--columns, the
# columns key, event_kind, --every, --interval) and nothing at all when it fails before its
# first row, its .mat file leaves no spill file; `check` warns about a large output.
# usage: sh outputs.sh ATDRIVE SOURCE_DIR WORK_DIR
set -u
# shellcheck source=../testlib.sh
. "$(dirname "$0")/../testlib.sh"

scen=$src/scenarios

# limited BLOCKS CMD...: CMD under a file-size limit (ulimit -f counts 512- or 1024-byte
# blocks depending on the shell; the limits below are far from the sizes either way), with
# SIGXFSZ ignored so that a write beyond the limit fails with EFBIG instead of killing.
limited() {
    (
        trap '' XFSZ
        ulimit -f "$1"
        shift
        "$@"
    )
}
# no_partials DIR: no temporary file of a writer is left in DIR.
no_partials() { [ -z "$(find "$1" -name '*.partial-*' 2>/dev/null)" ]; }
# printable TEXT: TEXT holds nothing but printable ASCII and newlines (nothing a terminal
# would act on, no raw byte of a file).
printable() { [ "$(printf '%s' "$1" | LC_ALL=C tr -d '\n\040-\176' | wc -c)" -eq 0 ]; }
# mode FILE: its permission bits in octal.
mode() { stat -c %a "$1"; }
# has TEXT STRING MESSAGE: TEXT holds STRING (literally) and nothing a terminal would act on.
has() {
    if printf '%s' "$1" | grep -qF -- "$2" && printable "$1"; then ok; else bad "$3: $1"; fi
}

# A run's CSV to plot.
expect 0 'wrote' "$cli" run "$scen/fig04_rig_lockup.cfg" --out "$work/data" --quiet
csv=$work/data/fig04_rig_lockup.csv

# ---- writes that fail ------------------------------------------------------------------
w=$work/small
mkdir -p "$w"
expect 1 "writing '$w/fig04_rig_lockup.mat' .*File too large" \
    limited 100 "$cli" run "$scen/fig04_rig_lockup.cfg" --out "$w" --format mat --quiet
check "[ ! -e '$w/fig04_rig_lockup.mat' ] && no_partials '$w'" ".mat left after a failed write"
for ext in png svg; do
    expect 1 "cannot write '$w/plot.$ext' .*File too large" \
        limited 20 "$cli" plot "$csv" --x time_s --y speed_ratio --out "$w/plot.$ext"
    check "[ ! -e '$w/plot.$ext' ] && no_partials '$w'" "$ext left after a failed write"
done
expect 1 "writing '$w/paper/fig04_rig_lockup.mat' .*File too large" \
    limited 100 "$cli" paper --out "$w/paper" --format mat
check "[ ! -e '$w/paper/report.html' ] && [ -z \"\$(ls '$w/paper')\" ]" \
    "paper --format mat left files after a failed write"
# The same commands without the limit write whole files: the checks above can fail.
expect 0 "wrote $w/fig04_rig_lockup.mat" \
    "$cli" run "$scen/fig04_rig_lockup.cfg" --out "$w" --format mat --quiet
check "[ \$(wc -c < '$w/fig04_rig_lockup.mat') -gt 200000 ]" ".mat control run"
expect 0 "wrote $w/plot.svg" "$cli" plot "$csv" --x time_s --y speed_ratio --out "$w/plot.svg"
check "tail -c 8 '$w/plot.svg' | grep -q '</svg>'" "SVG control run"

if [ -w /dev/full ]; then
    expect 1 "map: cannot write the table to standard output: No space left on device" \
        sh -c '"$0" map > /dev/full' "$cli"
    expect 1 "cannot write standard output: No space left on device" \
        sh -c '"$0" check "$1" > /dev/full' "$cli" "$scen/fig04_rig_lockup.cfg"
    expect 1 "cannot write standard output: No space left on device" \
        sh -c '"$0" --help > /dev/full' "$cli"
    expect 1 "cannot write standard output: No space left on device" \
        sh -c '"$0" run "$1" --out "$2" > /dev/full' "$cli" "$scen/fig04_rig_lockup.cfg" "$w/full"
    if "$cli" map > /dev/null 2>&1; then ok; else bad "map > /dev/null failed"; fi
fi

# ---- outputs onto what is not a regular file -------------------------------------------
n=$work/special
mkdir -p "$n/run" "$n/mat" "$n/paper"
mkfifo "$n/fifo.csv"
expect 1 "cannot write '$n/fifo.csv': it is a FIFO, not a regular file" \
    "$cli" map --out "$n/fifo.csv"
check "[ -p '$n/fifo.csv' ]" "map --out replaced a FIFO"
ln -s /dev/null "$n/null.csv"
expect 1 "cannot write '$n/null.csv': it is a symbolic link \\(to '/dev/null'\\)" \
    "$cli" map --out "$n/null.csv"
check "[ -L '$n/null.csv' ] && [ \"\$(readlink '$n/null.csv')\" = /dev/null ]" \
    "map --out replaced a link to /dev/null"
ln -s /dev/stdout "$n/stdout.png"
expect 1 "'$n/stdout.png': it is a symbolic link" \
    "$cli" plot "$csv" --x time_s --y speed_ratio --out "$n/stdout.png"
check "[ -L '$n/stdout.png' ]" "plot --out replaced a link to /dev/stdout"
mkfifo "$n/run/fig04_rig_lockup.csv"
expect 1 "it is a FIFO" "$cli" run "$scen/fig04_rig_lockup.cfg" --out "$n/run" --quiet
check "[ -p '$n/run/fig04_rig_lockup.csv' ]" "run replaced a FIFO"
ln -s /dev/null "$n/mat/fig04_rig_lockup.mat"
expect 1 "it is a symbolic link" \
    "$cli" run "$scen/fig04_rig_lockup.cfg" --out "$n/mat" --format mat --quiet
check "[ -L '$n/mat/fig04_rig_lockup.mat' ]" "run --format mat replaced a link"
echo "keep me" > "$n/victim.html"
ln -s "$n/victim.html" "$n/paper/report.html"
expect 1 "report.html': it is a symbolic link" "$cli" paper --out "$n/paper"
check "[ -L '$n/paper/report.html' ] && [ \"\$(cat '$n/victim.html')\" = 'keep me' ]" \
    "paper replaced or followed a link"
if [ "$(id -u)" -eq 0 ] && mknod "$n/null_device.csv" c 1 3 2>/dev/null; then
    expect 1 "it is a character device" "$cli" map --out "$n/null_device.csv"
    check "[ -c '$n/null_device.csv' ]" "map --out replaced a device node"
fi
check "no_partials '$n'" "a temporary file was left beside a refused output"

# ---- plot input ------------------------------------------------------------------------
p=$work/plot
mkdir -p "$p"
expect 1 "'/dev/zero' line 1: byte 0x00 is not text: a binary file" \
    timeout 30 "$cli" plot /dev/zero --x a --y b --out "$p/zero.png"
mkfifo "$p/in.fifo"
expect 1 "'$p/in.fifo' is empty" timeout 30 "$cli" plot "$p/in.fifo" --x a --y b --out "$p/f.png"
awk 'BEGIN { for (i = 0; i < 1000000; i++) printf "%sc%d", (i ? "," : ""), i; print "";
             for (i = 0; i < 1000000; i++) printf "%s%d", (i ? "," : ""), i % 7; print "" }' \
    > "$p/wide.csv"
expect 0 "wrote $p/wide.png \\(1 rows, 1 series\\)" \
    timeout 60 "$cli" plot "$p/wide.csv" --x c0 --y c999999 --out "$p/wide.png"
dd if=/dev/zero of="$p/huge.csv" bs=1 count=1 seek=1073741824 2>/dev/null
expect 1 "'$p/huge.csv' is 1073741825 bytes; files larger than 1 GiB" \
    timeout 30 "$cli" plot "$p/huge.csv" --x a --y b --out "$p/huge.png"
head -c 17000000 /dev/zero | tr '\000' a > "$p/long.csv"
expect 1 "line 1 is longer than 16 MiB" timeout 30 "$cli" plot "$p/long.csv" --x a --y b --out "$p/l.png"
printf 't,v\n0,1\n1,2\n# incomplete: the run stopped at t = 1 s\n' > "$p/comment.csv"
expect 0 "wrote $p/comment.png \\(2 rows, 1 series\\)" \
    "$cli" plot "$p/comment.csv" --x t --y v --out "$p/comment.png"
out=$("$cli" plot "$cli" --x a --y b --out "$p/bin.png" 2>&1)
has "$out" "is not text: a binary file" "plot of a binary file"
check "[ -z \"\$(ls '$p' | grep -v -e '\\.csv\$' -e '^in.fifo\$' -e '^wide.png\$' -e '^comment.png\$')\" ]" \
    "a refused plot left an image"

# ---- colliding scenario names ----------------------------------------------------------
c=$work/collide
mkdir -p "$c/sc"
ln -s "$src/params" "$c/params"
cp "$scen"/*.cfg "$c/sc/"
sed 's/^name = .*/name = "fig04_rig_lockup";/' "$scen/fig04_rig_open.cfg" > "$c/sc/fig04_rig_open.cfg"
expect 1 "$c/sc/fig04_rig_lockup.cfg and $c/sc/fig04_rig_open.cfg both have the scenario name \"fig04_rig_lockup\"" \
    "$cli" paper --scenarios "$c/sc" --out "$c/out"
check "[ -z \"\$(ls '$c/out')\" ]" "paper wrote files for colliding names"
cp "$scen/fig04_rig_open.cfg" "$c/sc/"
sed 's/^name = .*/name = "converter_characteristic";/' "$scen/fig11_neutral_coast.cfg" \
    > "$c/sc/fig11_neutral_coast.cfg"
expect 1 "$c/sc/fig11_neutral_coast.cfg: the scenario name \"converter_characteristic\" is the name of an output" \
    "$cli" paper --scenarios "$c/sc" --out "$c/out"
check "[ -z \"\$(ls '$c/out')\" ]" "paper wrote files for a name taken by a derived output"

# ---- terminal escapes ------------------------------------------------------------------
e=$work/escape
mkdir -p "$e"
# Scenario copies in $work/*/ find the parameter files at ../params.
ln -s "$src/params" "$work/params"
esc=$(printf '\033')
bad="$e/x${esc}[2Jy.cfg"
cp "$scen/fig04_rig_lockup.cfg" "$bad"
out=$("$cli" check "$bad" 2>&1)
has "$out" 'x\x1b[2Jy.cfg: ok: ' "check did not escape its file name"
out=$("$cli" "run${esc}]0;t" 2>&1)
has "$out" "unknown command 'run\x1b]0;t'" "an unknown command was echoed raw"
printf 't_s,v\377\302\233\n0,1\n1,2\n' > "$e/latin.csv"
out=$("$cli" plot "$e/latin.csv" --x t_s --y v --out "$e/x.png" 2>&1)
has "$out" 'available columns: t_s, v\xff\xc2\x9b' "column names were not escaped"
printf 'a,b\033[31m\n1,2\n' > "$e/esc.csv"
out=$("$cli" plot "$e/esc.csv" --x a --y b --out "$e/y.png" 2>&1)
has "$out" "line 1: byte 0x1b is not text" "an ESC in a CSV header"
out=$("$cli" run "$e/none${esc}[31m.cfg" 2>&1)
has "$out" "cannot open '$e/none\x1b[31m.cfg'" "a missing file's name was echoed raw"

# ---- the output path of run: columns, rows, nothing before the first row -----------------
r=$work/runout
f11=$scen/fig11_engine_braking.cfg
expect 0 'wrote' "$cli" run "$f11" --out "$r/full" --quiet
full=$r/full/fig11_engine_braking.csv
# col FILE NAME...: the named columns of FILE (by header), comma-separated.
col() {
    file=$1
    shift
    awk -F, -v names="$*" 'NR == 1 { n = split(names, want, " "); for (i = 1; i <= NF; i++) at[$i] = i }
        { line = ""; for (k = 1; k <= n; k++) line = line (k > 1 ? "," : "") $(at[want[k]]); print line }' "$file"
}
expect 0 'wrote .* \(5037 rows of 4 columns\)' \
    "$cli" run "$f11" --out "$r/sel" --quiet --columns 'gear, engine_speed_rpm,event_kind'
sel=$r/sel/fig11_engine_braking.csv
check "[ \"\$(head -1 '$sel')\" = 'time_s,gear,engine_speed_rpm,event_kind' ]" "--columns header"
check "[ \"\$(col '$sel' time_s gear engine_speed_rpm)\" = \"\$(col '$full' time_s gear engine_speed_rpm)\" ]" \
    "--columns values differ from the full output"
# event_kind: 5001 samples, and as many rows after an event as before one, at the same times.
check "[ \$(awk -F, '\$4 == 0' '$sel' | wc -l) -eq 5001 ] && [ \$(awk -F, '\$4 == 1' '$sel' | wc -l) -eq 18 ] && [ \$(awk -F, '\$4 == 2' '$sel' | wc -l) -eq 18 ]" \
    "event_kind counts"
check "awk -F, 'NR > 1 && \$4 == 1 { t = \$1 } NR > 1 && \$4 == 2 && \$1 != t { exit 1 }' '$sel'" \
    "event_kind 2 rows without their 1 row"
# time_s first wherever it is named; 'all' is the full file.
expect 0 'wrote' "$cli" run "$f11" --out "$r/t" --quiet --columns gear,time_s
check "[ \"\$(head -1 '$r/t/fig11_engine_braking.csv')\" = 'time_s,gear' ]" "time_s not first"
expect 0 'wrote' "$cli" run "$f11" --out "$r/all" --quiet --columns all,event_kind
check "[ \"\$(cut -d, -f1-41 '$r/all/fig11_engine_braking.csv')\" = \"\$(cat '$full')\" ]" \
    "--columns all,event_kind is not the full file plus a column"
# Bad selections: the column named, the nearest names, exit 1, nothing created.
expect 1 "--columns gear,engin_speed_rpm: unknown column 'engin_speed_rpm'; did you mean 'engine_speed_rpm'" \
    "$cli" run "$f11" --out "$r/new1" --columns gear,engin_speed_rpm
expect 1 "column 'gear' is named twice" "$cli" run "$f11" --out "$r/new1" --columns gear,gear
expect 1 "empty column name" "$cli" run "$f11" --out "$r/new1" --columns gear,,speed_ratio
expect 1 "empty column name" "$cli" run "$f11" --out "$r/new1" --columns ''
expect 1 "unknown column 'pump_radius'" "$cli" run "$f11" --out "$r/new1" --format mat --columns pump_radius
check "[ ! -e '$r/new1' ]" "a refused --columns created the output directory"
# The columns key of the scenario file, and --columns over it.
mkdir -p "$r/s"
sed -e "s#\.\./params#$src/params#" -e 's/^output_interval_s = 0.01;/&\ncolumns = ["gear", "speed_ratio"];/' \
    "$f11" > "$r/s/keyed.cfg"
expect 0 'wrote' "$cli" run "$r/s/keyed.cfg" --out "$r/key" --quiet
check "[ \"\$(head -1 '$r/key/fig11_engine_braking.csv')\" = 'time_s,gear,speed_ratio' ]" "columns key ignored"
expect 0 'wrote' "$cli" run "$r/s/keyed.cfg" --out "$r/key2" --quiet --columns flow_m3_s
check "[ \"\$(head -1 '$r/key2/fig11_engine_braking.csv')\" = 'time_s,flow_m3_s' ]" "--columns does not win over the key"
sed -e 's/columns = \["gear", "speed_ratio"\];/columns = ["gear", "sped_ratio"];/' "$r/s/keyed.cfg" > "$r/s/typo.cfg"
expect 1 "typo.cfg:[0-9]+: columns: unknown column 'sped_ratio'; did you mean 'speed_ratio'" \
    "$cli" check "$r/s/typo.cfg"
expect 1 "typo.cfg:[0-9]+: columns: unknown column" "$cli" run "$r/s/typo.cfg" --out "$r/new2"
check "[ ! -e '$r/new2' ]" "a refused columns key created the output directory"
sed -e 's/columns = \["gear", "speed_ratio"\];/columns = "gear";/' "$r/s/keyed.cfg" > "$r/s/scalar.cfg"
expect 1 "scalar.cfg:[0-9]+: columns = .*expected a non-empty array of output names" \
    "$cli" check "$r/s/scalar.cfg"
# --every N: rows of the full output, the first, every event row, the last.
expect 0 'wrote' "$cli" run "$f11" --out "$r/every" --quiet --every 10
ev=$r/every/fig11_engine_braking.csv
check "[ -z \"\$(grep -vxFf '$full' '$ev')\" ]" "--every rows differ from the full output"
check "[ \"\$(head -2 '$ev')\" = \"\$(head -2 '$full')\" ] && [ \"\$(tail -1 '$ev')\" = \"\$(tail -1 '$full')\" ]" \
    "--every lost the first or the last row"
check "[ \"\$(cut -d, -f1 '$ev' | uniq -d)\" = \"\$(cut -d, -f1 '$full' | uniq -d)\" ]" \
    "--every lost event rows"
check "[ \$(wc -l < '$ev') -eq \$((1 + 501 + 36)) ]" "--every 10 row count"
expect 2 "--every = 0 is out of range" "$cli" run "$f11" --every 0
expect 2 "--every 2.5: expected a whole number" "$cli" run "$f11" --every 2.5
# --interval: the rules of output_interval_s.
expect 0 'wrote .* \(2537 rows of 41 columns\)' "$cli" run "$f11" --out "$r/iv" --quiet --interval 0.02
expect 1 "--interval: output interval 60 s: out of range; allowed \(0, 50\] s" \
    "$cli" run "$f11" --out "$r/new3" --interval 60
expect 1 "--interval: output interval 1e-09 s: .* at most 1e\+08 rows" \
    "$cli" run "$f11" --out "$r/new3" --interval 1e-9
expect 2 "--interval 0: allowed" "$cli" run "$f11" --interval 0
check "[ ! -e '$r/new3' ]" "a refused --interval created the output directory"
# Nothing created before the first row: a bad file, an output path under a file, a target
# that is a directory.
printf 'kind = "rig";\n' > "$r/s/bad.cfg"
expect 1 "bad.cfg" "$cli" run "$r/s/bad.cfg" --out "$r/new4/deeper"
check "[ ! -e '$r/new4' ]" "a failed load created the output directory"
: > "$r/afile"
expect 1 "cannot create output directory '$r/afile/sub': '$r/afile' is not a directory" \
    "$cli" run "$f11" --out "$r/afile/sub"
mkdir -p "$r/dirtarget/fig11_engine_braking.csv"
expect 1 "it is a directory" "$cli" run "$f11" --out "$r/dirtarget"
check "[ -z \"\$(ls -A '$r/dirtarget/fig11_engine_braking.csv')\" ] && [ \$(ls '$r/dirtarget' | wc -l) -eq 1 ]" \
    "a refused target left files"
# A .mat file with a selection: event_kind added, no spill or temporary file left, and one
# run is one file, byte for byte.
expect 0 'wrote .*fig11_engine_braking.mat \(5037 rows of 4 columns\)' \
    "$cli" run "$f11" --out "$r/m1" --quiet --format mat --columns gear,speed_ratio
expect 0 'wrote .*fig11_engine_braking.mat \(5037 rows of 42 columns\)' \
    "$cli" run "$f11" --out "$r/m2" --quiet --format mat
expect 0 'wrote' "$cli" run "$f11" --out "$r/m3" --quiet --format mat
expect 0 'wrote .*fig11_engine_braking.mat \(537 rows of 42 columns\)' \
    "$cli" run "$f11" --out "$r/m4" --quiet --format mat --every 10
check "cmp -s '$r/m2/fig11_engine_braking.mat' '$r/m3/fig11_engine_braking.mat'" ".mat files of one run differ"
# The streamed file is the one libmatio writes of the same run (paper's one-shot writer).
expect 0 'report' "$cli" paper --out "$r/paper" --format mat
check "cmp -s '$r/m2/fig11_engine_braking.mat' '$r/paper/fig11_engine_braking.mat'" \
    "run's streamed .mat differs from libmatio's file of the same run"
check "[ \$(ls -A '$r/m2' | wc -l) -eq 1 ] && [ \$(wc -c < '$r/m1/fig11_engine_braking.mat') -lt \$(wc -c < '$r/m2/fig11_engine_braking.mat') ]" \
    "spill file left, or the selection ignored in the .mat file"
# check: the output estimate and the warning above a stated size.
expect 0 "warning: .*fig11_engine_braking.cfg: the run writes at least 5001 rows .* of 41 columns: up to 4.89 MiB as CSV, 1.6 MiB of values in a .mat file; above the stated size 1 MiB" \
    "$cli" check "$f11" --max-output-size 1M
expect 0 "warning: .* of 3 columns" "$cli" check "$r/s/keyed.cfg" --max-output-size 10k
check "[ -z \"\$('$cli' check '$f11' 2>&1 >/dev/null)\" ]" "check warned below 1 GiB"
expect 2 "--max-output-size '1X': expected a size" "$cli" check "$f11" --max-output-size 1X
# The estimate of a run with run's output options: 5001 samples, one in 3 kept and the last
# (1668 rows) of 2 columns, 83 KiB at most; a 0.5 s interval: 101 rows.
expect 0 "at least 1668 rows \\(duration_s = 50 s / output_interval_s = 0.01 s, one sample row in 3, plus two rows per event\\) of 2 columns: up to 81.4 KiB as CSV" \
    "$cli" check "$f11" --max-output-size 10k --columns time_s,engine_speed_rpm --every 3
check "[ -z \"\$('$cli' check '$f11' --max-output-size 100k --columns time_s,engine_speed_rpm --every 3 2>&1 >/dev/null)\" ]" \
    "check warned above the estimate of run --every 3 --columns (2 columns)"
expect 0 "at least 101 rows \\(duration_s = 50 s / output_interval_s = 0.5 s," \
    "$cli" check "$f11" --max-output-size 10k --interval 0.5
expect 1 "--columns nope: unknown column 'nope'" "$cli" check "$f11" --columns nope
expect 1 "--interval: output interval 1000000 s: out of range" "$cli" check "$f11" --interval 1e6
expect 2 "--every 2.5: expected a whole number" "$cli" check "$f11" --every 2.5

# ---- umask, UTF-8 for PLplot, ranges a double cannot span -------------------------------
u=$work/umask
mkdir -p "$u"
(umask 077 && "$cli" map --out "$u/m077.csv" > /dev/null)
check "[ \"\$(mode '$u/m077.csv')\" = 600 ]" "map --out under umask 077: $(mode "$u/m077.csv")"
(umask 002 && "$cli" map --out "$u/m002.csv" > /dev/null)
check "[ \"\$(mode '$u/m002.csv')\" = 664 ]" "map --out under umask 002: $(mode "$u/m002.csv")"
(umask 027 && "$cli" run "$scen/fig04_rig_lockup.cfg" --out "$u" --format mat --quiet > /dev/null &&
    "$cli" plot "$csv" --x time_s --y speed_ratio --out "$u/p.png" > /dev/null &&
    "$cli" plot "$csv" --x time_s --y speed_ratio --out "$u/p.svg" > /dev/null)
for f in fig04_rig_lockup.mat p.png p.svg; do
    check "[ \"\$(mode '$u/$f')\" = 640 ]" "$f under umask 027: $(mode "$u/$f")"
done
(umask 077 && "$cli" paper --out "$u/paper" > /dev/null)
for f in report.html fig04_rig_lockup.csv fig04_speed_ratio.png converter_characteristic.svg; do
    check "[ \"\$(mode '$u/paper/$f')\" = 600 ]" "paper's $f under umask 077: $(mode "$u/paper/$f")"
done

printf 't_s,v\377\n0,1\n1,2\n' > "$u/bad_utf8.csv"
out=$("$cli" plot "$u/bad_utf8.csv" --x t_s --y "$(printf 'v\377')" --title "$(printf 'T \377\376 \033x')" \
    --out "$u/utf8.png" 2>&1)
check "[ -s '$u/utf8.png' ] && ! printf '%s' \"\$out\" | grep -q PLPLOT" \
    "invalid UTF-8 reached PLplot: $out"
printf 't,v\n0,-1e308\n1,1e308\n' > "$u/wide_range.csv"
expect 1 "panel 1: y from -1e\\+308 to 1e\\+308 cannot be drawn" \
    "$cli" plot "$u/wide_range.csv" --x t --y v --out "$u/range.png"
check "[ ! -e '$u/range.png' ]" "a plot that cannot be drawn was written"
printf 't,v\n0,-1e299\n1,1e299\n' > "$u/big_range.csv"
expect 0 "wrote" "$cli" plot "$u/big_range.csv" --x t --y v --out "$u/big_range.png"
check "no_partials '$work'" "a temporary file was left"

finish
