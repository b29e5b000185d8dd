#!/bin/bash
# biped stress on both engines, same conditions, episodes and seed; from a snapshot of the pybullet branch.
set -u
SNAP=${SNAP:-$(git rev-parse --show-toplevel)}  # a clean checkout of the commit the runs used (git archive)
OUT=${OUT:-$SNAP/docs/data/sim2sim}
C=nominal,push_100,push_150,push_150_side,action_latency_20ms,obs_latency_20ms,friction_0.3,friction_1.5,trunk_mass_1.2,link_mass_1.1,kp_0.8,kp_1.2,slope_up_5deg,slope_down_5deg,steps_2cm
EP=4
cd $SNAP
for policy in ${POLICIES:-omni-v2 kid-omni-v1}; do  # e.g. POLICIES="omni-v3 kid-omni-v2"
  for engine in pybullet mujoco; do
    tmp=$OUT/.tmp-$policy-$engine
    rm -rf $tmp
    start=$(date +%s)
    PYTHONPATH=$SNAP python -m biped stress --policy models/policies/$policy --engine $engine --episodes $EP --steps 1800 \
      --seed 0 --conditions $C --out $tmp --no-figures > $tmp.log 2>&1
    rc=$?
    echo "$policy $engine rc=$rc $(( $(date +%s) - start )) s" >> $OUT/.runs.log
    if [ $rc -eq 0 ]; then mkdir -p $OUT/$policy; rm -rf $OUT/$policy/$engine; mv $tmp $OUT/$policy/$engine; fi
  done
done
echo done >> $OUT/.runs.log
