# A small run of the three stages of Algorithm 1 that trains on lavapipe in minutes: a tiny
# ResNet at 64 x 64 on a synthetic set. Make the data first (tools/setup.sh does both):
#   auface synth --model build/models/ict_narrow.h5 -o build/data/synth-small --subjects 32 --frames 6 --size 64
#   auface train configs/synth-small.yaml --model build/models/ict_narrow.h5 -o build/runs/synth-small
# Relative paths are against this file's folder. Keys: docs/training.md.
network:
  arch: tiny
  norm: group          # batch statistics of 6 images at 1 x 1 in the last stage are degenerate
  size: 64
data:
  train: ../build/data/synth-small/manifest.jsonl   # rows of split "train"
  val: ../build/data/synth-small/manifest.jsonl     # rows of split "val" (held-out subjects)
  align: true          # the front end's 5-point crop, as `auface reconstruct` sees photos
  skin_mask: false     # synthetic faces: every face pixel counts
batch: 6
seed: 1
optim:
  weight_decay: 1.0e-4
  max_grad_norm: 10
schedule:
  log_every: 10
  checkpoint_every: 100
  keep: 3
  validate_every: 100
  validate_images: 24
stages:
  - name: baseline                   # stage 1: identity-aware baseline
    sampling: triplets
    group: 3
    steps: 300
    lr: 2.0e-3
    lr_floor: 0.2
    terms: {img: 1.0, lmk: 3.0e-2, G: 1.0e-2, id: 1.0e-2, sp_beta: 1.0e-4, sp_alpha: 1.0e-4, sp_delta: 1.0e-3}
  - name: au-label                   # stage 2: AU-labelled rows, L_au-label joins, L_id leaves
    sampling: labelled
    steps: 100
    lr: 1.0e-3
    lr_floor: 0.2
    terms: {img: 1.0, lmk: 3.0e-2, G: 1.0e-2, au_label: 1.0e-1, sp_beta: 1.0e-4, sp_alpha: 1.0e-4, sp_delta: 1.0e-3}
  - name: au-prior                   # stage 3: L_au-corr instead of L_au-label, all rows
    sampling: plain
    steps: 100
    lr: 5.0e-4
    lr_floor: 0.2
    terms: {img: 1.0, lmk: 3.0e-2, G: 1.0e-2, au_corr: 1.0e-2, sp_beta: 1.0e-4, sp_alpha: 1.0e-4, sp_delta: 1.0e-3}
