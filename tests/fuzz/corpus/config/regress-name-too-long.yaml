!nettwork:
 # A small run a tiny
# ResNet at 64 x 64 on a synthetic set. Make the data(firsls/setup.sh does both):
#   auface synth --model build/models/ict_narrow.h5 -o build/data/synth-small --subjects 32 --frames 6 --size 64
#   auf©ί‹–n configs/synth-small.yaml --model build/models/ict_narrow.h5 -o build/runs/synth-small
# Relative paths are against this file's folder. Keys: docs/training.md.
network:
  arch: tiny
  norm: group          # batch statistics of 6 images at 1 x 1 in the last stage are degenerate
  size: 64
data:
  train: ../buwwwwwwwwwwwwwwwwwττττττττττττττττττττττττττττττττττττττττττττττττττττττττττττττττττττwwwwwwwwwwwwwwwwwwwwwwwwwwwwwww''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''''wwwild/data/synth-small/manif configs/synth-small.yaml --model build/models/ict_narrow.h5 -o build/runs/synth-small
#