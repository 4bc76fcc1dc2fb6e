# A small run of the three stages of Algorithm 1 that trains on lavapipe in about eleven minutes:
# a tiny ResNet at 64 x 64, with the crop's landmarks as a second input of its last layer, on a
# synthetic set of 1000 identities (held-out vertex error -25 % against the mean face, AU F1
# 0.42 after stage 1 and 0.80 after stage 2; docs/training.md). Make the data first:
#   auface synth --model build/models/ict_narrow.h5 -o build/data/synth-small --subjects 1000 --frames 3 --size 64 --val-share 0.1
#   auface train configs/synth-small.yaml --model build/models/ict_narrow.h5 -o build/runs/synth-small
# Relative paths are against this file's folder. Keys: docs/training.md, which also has what
# this run measured (figures per stage).
network:
  arch: tiny
  norm: group          # batch statistics of a few images at 2 x 2 in the last stage are degenerate
  size: 64
  landmarks: true      # the crop's 68 landmarks feed the last layer too (not in the paper; docs/training.md)
data:
  train: ../build/data/synth-small/manifest.jsonl   # rows of split "train"
  val: ../build/data/synth-small/manifest.jsonl     # rows of split "val" (held-out subjects)
  align: true          # the front end's 5-point crop, as `auface reconstruct` sees photos
  skin_mask: false     # synthetic faces: every face pixel counts
batch: 24              # on lavapipe a step's cost is mostly per dispatch: 24 images run 2x the images/s of 6
seed: 1
optim:
  weight_decay: 1.0e-4
  max_grad_norm: 10
schedule:
  log_every: 20
  checkpoint_every: 200
  keep: 2
  validate_every: 150
  validate_images: 96
# L_G (Eq. 15) is left out here: it regularises eta, which a run this short hardly moves, and
# costs two thirds of a step on lavapipe; configs/paper.yaml keeps it. The landmark weight is
# 10x the fit's: with 3e-2 the network's landmarks improve at half the rate (1.57 px after 600
# steps of batch 6 against 1.43 px after 500 with 0.3). sp_beta 5e-3 is near the fit's MAP
# weight (sigma^2 w_lmk / 68 = 1e-2 at 1.5 px); at 1e-4 the landmark term explains expression
# with identity.
stages:
  - name: baseline                   # stage 1: identity-aware baseline
    sampling: triplets
    group: 3
    steps: 300
    lr: 2.0e-3
    lr_floor: 0.2
    terms: {img: 1.0, lmk: 0.3, id: 1.0e-2, sp_beta: 5.0e-3, sp_alpha: 1.0e-4, sp_delta: 1.0e-3}
  - name: au-label                   # stage 2: AU-labelled rows, L_au-label joins, L_id leaves
    sampling: labelled
    steps: 600
    lr: 2.0e-3
    lr_floor: 0.1
    terms: {img: 1.0, lmk: 0.3, au_label: 1.0, sp_beta: 5.0e-3, sp_alpha: 1.0e-4, sp_delta: 1.0e-3}
  - name: au-prior                   # stage 3: L_au-corr instead of L_au-label, all rows
    sampling: plain
    steps: 150
    lr: 5.0e-4
    lr_floor: 0.2
    terms: {img: 1.0, lmk: 0.3, au_corr: 1.0e-2, sp_beta: 5.0e-3, sp_alpha: 1.0e-4, sp_delta: 1.0e-3}
