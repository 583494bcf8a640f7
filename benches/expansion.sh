#!/usr/bin/env bash
# Expansion time and peak memory of `#[backstepping]` / `#[sliding_mode]` through a real
# `cargo check` of a user crate in the dev profile (the profile proc macros run in), for the
# large and deep inputs of issue 12.
#
#   benches/expansion.sh [SMC_ROOT]      # default: this checkout
#
# SMC_ROOT is the smc checkout whose smc-runtime the user crate depends on (give another
# checkout to compare). Each case is checked once to build the dependencies, then its
# lib.rs is touched and `cargo check` is timed with /usr/bin/time -v: wall time, and the
# maximum resident set size of the largest process (rustc). Prints a Markdown table.
set -euo pipefail
root="$(cd "${1:-$(dirname "$0")/..}" && pwd)"
work="${TMPDIR:-/tmp}/smc-expansion-bench-$(echo "$root" | md5sum | cut -c1-8)"
mkdir -p "$work/src"
cat > "$work/Cargo.toml" <<EOF
[package]
name = "expansion-bench"
version = "0.0.0"
edition = "2024"
publish = false

[dependencies]
smc-runtime = { path = "$root/smc-runtime" }

[workspace]
EOF

# Generators (python3: the inputs are tens of thousands of tokens).
gen() {
  python3 - "$@" <<'PY'
import sys
case, mac = sys.argv[1], sys.argv[2]
def plant(items, fields="pub p: f64"):
    if mac == "sliding_mode":
        items = items + ["reaching = input_units"]  # #[sliding_mode] requires it stated
    return f"use smc_runtime::{mac};\n#[{mac}({', '.join(items)})]\npub struct P {{ {fields} }}\n"
if case == "three_2000_term":
    terms = lambda i: " + ".join(f"{(j % 97 + 1) / 1000} * x{j % i + 1} * x{(j // 3) % i + 1}" for j in range(2000))
    items = ["state(x1, x2, x3)", "input(u)"] + [
        f"der(x{i}) = {'x%d' % (i + 1) if i < 3 else 'u'} + {terms(i)}" for i in (1, 2, 3)]
elif case == "sum_5000":
    items = ["state(x1, x2)", "input(u)",
             "der(x1) = x2 + " + " + ".join(f"{(j % 89 + 1) / 100} * x{j % 2 + 1}" for j in range(5000)),
             "der(x2) = u"]
elif case == "chain_5000":
    items = ["state(x1, x2)", "input(u)", "der(x1) = x2 + x1" + ".sin()" * 5000, "der(x2) = u"]
elif case == "powi_1e6":
    items = ["state(x)", "input(u)", "der(x) = u + x.powi(1_000_000)"]
elif case.startswith("dense_"):
    n = int(case.split("_")[1])
    items = [f"state({', '.join(f'x{i}' for i in range(1, n + 1))})", "input(u)"]
    for i in range(1, n + 1):
        f = " + ".join(f"0.1 * x{j}.sin() * x{i}" for j in range(1, i + 1))
        nxt = f"x{i + 1}" if i < n else "u * (1.0 + 0.1 * x1.cos())"
        items.append(f"der(x{i}) = {nxt} + {f}")
else:
    raise SystemExit(f"unknown case {case}")
print(plant(items))
PY
}

measure() { # case macro
  gen "$1" "$2" > "$work/src/lib.rs"
  (cd "$work" && cargo check -q >/dev/null 2>&1 || true)   # dependencies
  touch "$work/src/lib.rs"
  local log="$work/time.log" out="$work/check.log"
  (cd "$work" && /usr/bin/time -v cargo check -q >"$out" 2>"$log.err"; echo $? > "$log.rc") || true
  local secs kb rc outcome
  secs=$(grep "Elapsed (wall clock)" "$log.err" | awk '{print $NF}' | awk -F: '{ if (NF == 3) print $1*3600+$2*60+$3; else print $1*60+$2 }')
  kb=$(grep "Maximum resident set size" "$log.err" | awk '{print $NF}')
  rc=$(cat "$log.rc")
  if grep -q "overflowed its stack\|SIGSEGV" "$log.err"; then outcome="rustc crashed (stack overflow)"
  elif [ "$rc" = 0 ]; then outcome="expanded"
  else outcome="error: $(grep -m1 '^error' "$log.err" | cut -c8-110)"; fi
  printf '| %s | %s | %.2f | %d | %s |\n' "$1" "$2" "$secs" "$((kb / 1024))" "$outcome"
}

echo "smc at $root; $(nproc) CPUs; load $(cut -d' ' -f1-3 /proc/loadavg)"
echo
echo "| input | macro | cargo check s | peak MB | outcome |"
echo "|---|---|---:|---:|---|"
for c in ${CASES:-three_2000_term sum_5000 chain_5000 powi_1e6 dense_12 dense_16 dense_20}; do
  for m in ${MACROS:-backstepping}; do measure "$c" "$m"; done
done
