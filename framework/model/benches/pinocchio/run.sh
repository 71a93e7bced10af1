#!/usr/bin/env bash
# Pinocchio side by side with humotion-model on the same URDF (BENCHMARKS.md, issue 14).
# Installs the pinned `pin` wheel (Pinocchio's C++ headers and libraries), Eigen's and
# urdfdom's headers into a venv under target/, builds compare.cpp with g++ -O3 (the
# algorithms header-only, as fast as Pinocchio gets them; -march=native is left out because
# the wheel's prebuilt URDF parser then disagrees on Eigen's alignment and crashes), runs it
# on the human arm, then humotion's criterion bench on the same arm and state.
# Not part of CI (it downloads about 100 MB). Usage: framework/model/benches/pinocchio/run.sh
set -euo pipefail
cd "$(dirname "$0")/../../../.."
venv=target/pinocchio-venv
[[ -x $venv/bin/python ]] || python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check \
  pin==4.1.0 cmeel-eigen==3.4.1 cmeel-urdfdom-headers==3.0.0
prefix=$(echo "$venv"/lib/python3*/site-packages/cmeel.prefix)
# What Pinocchio's CMake configuration would define (its INTERFACE_COMPILE_DEFINITIONS).
defines=(-DNDEBUG -DPINOCCHIO_WITH_URDFDOM -DPINOCCHIO_URDFDOM_HEADERS_MAJOR_VERSION=3
  -DPINOCCHIO_URDFDOM_HEADERS_MINOR_VERSION=0 -DPINOCCHIO_URDFDOM_HEADERS_PATCH_VERSION=0
  -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_MPL_LIMIT_LIST_SIZE=30
  -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_FUSION_INVOKE_MAX_ARITY=12)
g++ -std=c++17 -O3 "${defines[@]}" -I"$prefix/include" -I"$prefix/include/eigen3" \
  -I"$prefix/include/urdfdom_headers" -I"$prefix/include/urdfdom" \
  framework/model/benches/pinocchio/compare.cpp -o target/pinocchio-compare \
  -L"$prefix/lib" -Wl,-rpath,"$prefix/lib" -lpinocchio_parsers -lpinocchio_default \
  -lboost_filesystem -lboost_serialization
target/pinocchio-compare framework/model/robots/human_arm.urdf hand
cargo bench -p humotion-model --bench dynamics -- --noplot 2>&1 | grep -E '^7-DoF|time:'
