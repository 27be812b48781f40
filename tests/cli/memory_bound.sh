#!/bin/sh
# kiln-compile --max-memory: a scene that needs more than the bound ends with a located message,
# exit status 1 and neither the output nor its temporary file; with room to spare it compiles.
# Usage: memory_bound.sh KILN_COMPILE WORK_DIR
set -u
compile=$1 work=$2
mkdir -p "$work" && cd "$work" || exit 1
rm -f big.kiln big.kiln.tmp-*
# 200 000 triangles in a strip of quads (about 40 MiB of compiler working memory).
awk 'BEGIN { for (i = 0; i <= 100000; i++) { printf "v %d 0 0\nv %d 1 0\n", i, i }
             for (i = 0; i < 100000; i++) { a = 2 * i + 1; printf "f %d %d %d\nf %d %d %d\n", a, a + 2, a + 1, a + 1, a + 2, a + 3 } }' > big.obj
cat > big.json << JSON
{ "Materials": { "white": { "TYPE": "Diffuse", "RGB": [0.8, 0.8, 0.8] } },
  "Camera": { "RES": [32, 32], "FOVY": 45, "ITERATIONS": 1, "DEPTH": 2, "FILE": "big",
              "EYE": [50000, 0.5, 80000], "LOOKAT": [50000, 0.5, 0], "UP": [0, 1, 0] },
  "Objects": [ { "TYPE": "mesh", "FILE": "$work/big.obj", "MATERIAL": "white",
                 "TRANS": [0, 0, 0], "ROTAT": [0, 0, 0], "SCALE": [1, 1, 1] } ] }
JSON
"$compile" big.json --max-memory 8M -o big.kiln > small.txt 2>&1
rc=$?
cat small.txt
[ $rc -eq 1 ] || { echo "FAIL: exit $rc under --max-memory 8M (expected 1)"; exit 1; }
[ ! -e big.kiln ] && ! ls | grep -q 'big.kiln.tmp' || { echo "FAIL: output left behind"; exit 1; }
grep -q "big.json: out of host memory while compiling.*--max-memory 8M.*no output written" small.txt ||
    { echo "FAIL: message"; exit 1; }
"$compile" big.json --max-memory 2G -o big.kiln > large.txt 2>&1 || { cat large.txt; echo "FAIL: 2G bound"; exit 1; }
echo "memory bound: refused at 8M, compiled at 2G: OK"
