#!/bin/sh
# Regenerate sample_data/ bit for bit: the four paper cases at the paper's experimental chain lengths
# (AR1 32, R1 34, AR2 38, R2 39 beads), every particle, five repetitions, default (realistic) noise,
# native format gzip-compressed (deterministic gzip: no file name, mtime 0).
# Run from the repository root:  sh sample_data/make_sample_data.sh
# --force replaces only folders written by ldvkit synth (it refuses anything else).
set -e
cd "$(dirname "$0")/.."
ldvkit synth --case AR1 --repetitions 5 --seed 1 --gzip --force -q -o sample_data/AR1
ldvkit synth --case R1  --repetitions 5 --seed 2 --gzip --force -q -o sample_data/R1
ldvkit synth --case AR2 --repetitions 5 --seed 3 --gzip --force -q -o sample_data/AR2
ldvkit synth --case R2  --repetitions 5 --seed 4 --gzip --force -q -o sample_data/R2
# a dissipative AR1 chain for `ldvkit fit` (dashpot 4.449 N s/m: e = 0.99 for two beads at 0.94 m/s); every particle,
# two repetitions, records to 1 ms (the leading pulse has reached the wall): small enough to bundle
ldvkit synth --case AR1 --repetitions 2 --seed 5 --damping 4.449 --post-trigger 1e-3 --gzip --force -q -o sample_data/AR1_dissipative
