#pragma once
// Training checkpoints as one safetensors file: the network's state dict under torchvision's
// names, the AdamW moments as "optim.exp_avg.<name>" / "optim.exp_avg_sq.<name>", and the
// counters (step, skipped, clipped, learning rate, arch) in the metadata. Written through a
// temporary file and renamed; loading checks every tensor's presence and shape first and
// changes nothing when any check fails.
#include <map>
#include <string>

#include "nn/optim.h"
#include "nn/resnet.h"

namespace auface::nn {

// `extra` joins the metadata (the trainer's run state).
void save_checkpoint(const std::string& path, const ResNet& net, const AdamW* opt,
                     const std::map<std::string, std::string>& extra = {});
// opt may be null (weights only). Missing optimizer tensors are an error when opt is given.
// Returns the file's metadata.
std::map<std::string, std::string> load_checkpoint(const std::string& path, ResNet& net, AdamW* opt);

}  // namespace auface::nn
