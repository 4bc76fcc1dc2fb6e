# Algorithm 1 of the paper as written, for BP4D + CelebA manifests on a GPU. Numbers the
# paper gives: F = 3 triplets and 5 epochs in stage 1, two BP4D folds in stage 2, CelebA + two
# BP4D folds, batch 30 and 170k iterations in stage 3, tau = 0.15 and epsilon = 0.05 (Eq. 7),
# ResNet-50. Numbers it does not give are ours and marked "ours": the loss weights (from
# Deep3DFaceRecon's for L_img, L_lmk and L_sp; ours for the AU terms, L_G and L_id), the learning
# rates and schedule, and stage 1 and 2 step counts (5 epochs of a ~140k-frame BP4D triplet
# set at batch 30 is about 23k steps; stage 2 ours).
# Make the manifests first (docs/datasets.md): bp4d-folds12.jsonl holds the two training folds
# (split "train") and fold 3 (split "val"); celeba-bp4d.jsonl holds CelebA and the two folds.
model: ../build/models/bfm_au.h5     # the face model the network regresses (BFM or ICT)
network:
  arch: resnet50
  norm: batch
  size: 224
  pretrained: ../build/models/resnet50_imagenet.safetensors   # torchvision weights (tools/torch_to_safetensors.py)
  landmarks: false     # the paper's network reads the image only; true adds the crop's landmarks (docs/training.md)
data:
  train: ../data/bp4d-folds12.jsonl
  val: ../data/bp4d-folds12.jsonl
  align: true
  skin_mask: true
batch: 30
seed: 1
optim:
  weight_decay: 1.0e-4               # ours
  max_grad_norm: 10                  # ours
objective:
  landmark_weights: deep3d
  tau: 0.15
  epsilon: 0.05
schedule:
  log_every: 50
  checkpoint_every: 2000
  keep: 5
  validate_every: 2000
  validate_images: 1500
stages:
  - name: baseline                   # stage 1: L_img + L_lmk + L_G + L_id + L_sp, F = 3 triplets
    sampling: triplets
    group: 3
    steps: 23000                     # ~5 epochs of BP4D triplets at batch 30
    lr: 1.0e-4                       # ours (Deep3DFaceRecon's)
    lr_floor: 0.1
    terms: {img: 1.92, lmk: 1.6e-3, G: 1.0e-2, id: 1.0, sp_beta: 1.0e-4, sp_alpha: 1.0e-4, sp_delta: 1.7e-3}
  - name: au-label                   # stage 2: AU-labelled BP4D folds; L_au-label in, L_id out
    sampling: labelled
    steps: 20000                     # ours
    lr: 5.0e-5                       # ours
    lr_floor: 0.1
    terms: {img: 1.92, lmk: 1.6e-3, G: 1.0e-2, au_label: 0.1, sp_beta: 1.0e-4, sp_alpha: 1.0e-4, sp_delta: 1.7e-3}
  - name: au-prior                   # stage 3: CelebA + two BP4D folds; L_au-corr in, L_au-label out
    sampling: mixed                  # each batch half CelebA, half BP4D (the share is ours)
    mix: {celeba: 0.5, bp4d: 0.5}    # the rows' source: the merged manifests' file stems
    train: ../data/celeba-bp4d.jsonl  # auface data merge celeba.jsonl bp4d.jsonl --split train -o ...
    steps: 170000
    lr: 5.0e-5                       # ours
    lr_floor: 0.05
    terms: {img: 1.92, lmk: 1.6e-3, G: 1.0e-2, au_corr: 0.05, sp_beta: 1.0e-4, sp_alpha: 1.0e-4, sp_delta: 1.7e-3}
