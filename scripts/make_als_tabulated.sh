#!/bin/bash
# Write vehicles/als_tabulated.toml: the paper's vehicle (vehicles/als.toml) with its
# aerodynamics as tables sampled from Appendix A's model by `ascentmc aero-table` (bicubic
# Hermite between the knots, docs/vehicle.md). Mach knots dense through the transonic drag rise
# and with one at C_M2's M0 = 1.3713067220255 (where Appendix A's C_M changes its width);
# alpha knots every 5 deg (Appendix A is quadratic in alpha at most, which the table's
# interpolation reproduces exactly). tests/aero_tables.rs checks that the shipped table is
# Appendix A at every knot, bit for bit, and the rest of the file als.toml's.
#   scripts/make_als_tabulated.sh [ascentmc binary] > vehicles/als_tabulated.toml
set -euo pipefail
B=${1:-target/release/ascentmc}
MACH=${MACH:-0:0.05:3,1.3713067220255,3:0.1:6,6:0.5:12,12:1:32}
ALPHA=${ALPHA:--30:5:30}
cat <<HEAD
# The paper's vehicle with tabulated aerodynamics: vehicles/als.toml with its [aerodynamics]
# as C_L, C_D and C_M tables over Mach x alpha sampled from Appendix A's model (the method:
# scripts/make_als_tabulated.sh, which wrote this file). The rest is als.toml's, unchanged.
# ascentmc flies the table bicubic (C1) between its knots; its optimum and closed loop agree with
# als.toml's within the bounds of docs/validation.md ("Tabulated aerodynamics").

HEAD
# als.toml without its own header comment and [aerodynamics] block, renamed.
awk 'BEGIN{skip=0; body=0}
     /^name = / {body=1; print "name = \"als_tabulated\""; next}
     /^description = / {print "description = \"The paper'"'"'s ALS-like booster with Appendix A'"'"'s aerodynamics as tables (C_L, C_D, C_M over Mach x alpha)\""; next}
     /^\[aerodynamics\]/ {skip=1; next}
     /^\[/ {skip=0}
     body && !skip {print}' vehicles/als.toml | sed '/^$/N;/^\n$/D' > /tmp/als_tab_body.$$
# The table goes where als.toml's [aerodynamics] was: after [atmosphere].
awk -v table="$("$B" aero-table --mach "$MACH" --alpha-deg="$ALPHA" | sed "s|--mach $MACH|--mach $MACH|")" '
     /^\[initial\]/ {print table; print ""}
     {print}' /tmp/als_tab_body.$$
rm -f /tmp/als_tab_body.$$
