#!/usr/bin/env bash
# The committed runs' gains through the gate in the controller's terms (README, 'The gate'):
# each set from its former report, re-gated with today's defaults (2 gate seeds), into docs/export/controller_gate/.
set -u
cd "$(dirname "$0")/../.."
mkdir -p docs/export/controller_gate
python -m pidtune.cli export --gains J1=541.0066528320312,0.6455046534538269,30.112728118896484 --gains J2=233.6333770751953,0.6135674118995667,3.3024256229400635 --plant realistic --format ros2 --out docs/export/controller_gate/cmaes_p5_run.ros2.yaml --overwrite
python -m pidtune.cli export --gains J1=1000.0,0.6061617136001587,51.193416595458984 --gains J2=377.3287658691406,0.0990879014134407,5.60188627243042 --plant realistic --format ros2 --out docs/export/controller_gate/cmaes_randomized_run.ros2.yaml --overwrite
python -m pidtune.cli export --gains J1=377.34527587890625,0.4169171452522278,52.36122131347656 --gains J2=360.4551086425781,0.5766668915748596,4.723727226257324 --plant realistic --format ros2 --out docs/export/controller_gate/cmaes_run.ros2.yaml --overwrite
python -m pidtune.cli export --gains J1=386.910888671875,0.5491822957992554,52.70978927612305 --gains J2=366.07208251953125,0.30527380108833313,4.857588291168213 --plant realistic --format ros2 --out docs/export/controller_gate/default_run.ros2.yaml --overwrite
python -m pidtune.cli export --gains J2=30.0,0.0,100.0 --plant realistic --format ros2 --out docs/export/controller_gate/j2_kd_max.ros2.yaml --overwrite
python -m pidtune.cli export --gains J1=501.7005920410156,0.21272821724414825,38.769779205322266 --gains J2=243.88636779785156,0.8031120300292969,3.472008228302002 --plant realistic --format ros2 --out docs/export/controller_gate/randomized_run.ros2.yaml --overwrite
python -m pidtune.cli export --gains J1=981.2059326171875,0.47267991304397583,62.374061584472656 --gains J2=971.2941284179688,0.5215530395507812,27.085702896118164 --plant ideal --format ros2 --out docs/export/controller_gate/thesis_run.ros2.yaml --overwrite
python -m pidtune.cli export --gains J1=981.2059326171875,0.47267991304397583,62.374061584472656 --gains J2=971.2941284179688,0.5215530395507812,27.085702896118164 --plant realistic --format ros2 --out docs/export/controller_gate/thesis_run_on_realistic.ros2.yaml --overwrite
