// A policy file's deterministic actor as an ONNX model (`hsac export --format onnx`), for engines
// that import ONNX (Unity Sentis, Unreal NNE, ONNX Runtime). Opset 13, standard operators only:
//
//   obs [N, obs] ─► Gemm (transB) ─► Relu | LeakyRelu | Tanh ─► ... ─► Gemm ─► head [N, n_head]
//   head[:, logits of component i] ─► Softmax ─► ArgMax (first maximum) ─► Concat ─► "discrete" int64 [N, D]
//   head[:, means] (+ Atanh(Clip(Gemm(obs, passthrough)))) ─► radial flows per head ─► Tanh
//       ─► "normalized" [N, C] ─► · (hi − lo)/2 + (hi + lo)/2 ─► "continuous" [N, C]
//
// The deterministic action is hsac's (nn::policy_act with no noise): the most probable choice of each
// discrete component and the mean continuous action through the flows. A radial flow is
// z + β·h·(z − z0), h = 1/(α + sqrt(‖z − z0‖² + ε)), with α = eˣ and β = −α + eʸ folded into
// constants. Outputs absent from the policy (no discrete or no continuous part) are left out.
#pragma once

#include <string>

#include "nn/policy_file.h"

namespace hsac::exporter {

// the serialised ModelProto, validated by onnx::checker::check_model (std::runtime_error names
// what the checker refused)
std::string policy_to_onnx(const nn::PolicyFile& f);

}  // namespace hsac::exporter
