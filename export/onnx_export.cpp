#include "export/onnx_export.h"

#include <cmath>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "kernels/radial_flow.h"
#include "nn/policy.h"

#include <onnx/checker.h>
#include <onnx/onnx_pb.h>

namespace hsac::exporter {

namespace {

constexpr int kOpset = 13;

// a graph under construction: fresh value names, initializers and nodes
class Builder {
public:
    explicit Builder(onnx::GraphProto* g) : g_(g) {}

    std::string fresh(const std::string& stem) { return stem + "_" + std::to_string(n_++); }

    std::string floats(const std::string& stem, const std::vector<float>& v,
                       const std::vector<std::int64_t>& dims) {
        onnx::TensorProto* t = g_->add_initializer();
        const std::string name = fresh(stem);
        t->set_name(name);
        t->set_data_type(onnx::TensorProto_DataType_FLOAT);
        for (std::int64_t d : dims) t->add_dims(d);
        for (float x : v) t->add_float_data(x);
        return name;
    }

    std::string ints(const std::string& stem, const std::vector<std::int64_t>& v) {
        onnx::TensorProto* t = g_->add_initializer();
        const std::string name = fresh(stem);
        t->set_name(name);
        t->set_data_type(onnx::TensorProto_DataType_INT64);
        t->add_dims(std::int64_t(v.size()));
        for (std::int64_t x : v) t->add_int64_data(x);
        return name;
    }

    onnx::NodeProto* node(const std::string& op, const std::vector<std::string>& in, const std::string& out) {
        onnx::NodeProto* n = g_->add_node();
        n->set_op_type(op);
        n->set_name(fresh(op));
        for (const std::string& s : in) n->add_input(s);
        n->add_output(out);
        return n;
    }

    // one output named after the op
    std::string op(const std::string& op, const std::vector<std::string>& in) {
        const std::string out = fresh(op);
        node(op, in, out);
        return out;
    }

    static void attr(onnx::NodeProto* n, const std::string& name, std::int64_t v) {
        onnx::AttributeProto* a = n->add_attribute();
        a->set_name(name);
        a->set_type(onnx::AttributeProto_AttributeType_INT);
        a->set_i(v);
    }

    static void attr(onnx::NodeProto* n, const std::string& name, float v) {
        onnx::AttributeProto* a = n->add_attribute();
        a->set_name(name);
        a->set_type(onnx::AttributeProto_AttributeType_FLOAT);
        a->set_f(v);
    }

    // columns [c0, c1) of a (N, ·) value
    std::string columns(const std::string& x, int c0, int c1) {
        return op("Slice", {x, ints("start", {c0}), ints("end", {c1}), ints("axis", {1})});
    }

    void value(onnx::ValueInfoProto* v, const std::string& name, int elem, int width) {
        v->set_name(name);
        onnx::TypeProto_Tensor* t = v->mutable_type()->mutable_tensor_type();
        t->set_elem_type(elem);
        t->mutable_shape()->add_dim()->set_dim_param("N");
        t->mutable_shape()->add_dim()->set_dim_value(width);
    }

    onnx::GraphProto* g_;

private:
    int n_ = 0;
};

// the torso and head: Gemm per layer with the hidden activation, identity last
std::string torso(Builder& b, const nn::PolicyFile& f, const nn::Policy& pol) {
    const nn::Mlp& net = pol.net;
    std::string x = "obs";
    for (int l = 0; l < net.layers(); l++) {
        const int I = net.dims[std::size_t(l)], O = net.dims[std::size_t(l) + 1];
        const float* w = f.params.data() + net.w[std::size_t(l)];
        const float* bias = f.params.data() + net.b[std::size_t(l)];
        const std::string W =
            b.floats("W" + std::to_string(l), std::vector<float>(w, w + std::size_t(O) * I), {O, I});
        const std::string B = b.floats("b" + std::to_string(l), std::vector<float>(bias, bias + O), {O});
        const std::string y = b.fresh("dense");
        Builder::attr(b.node("Gemm", {x, W, B}, y), "transB", std::int64_t(1));
        x = y;
        if (l + 1 == net.layers()) break;
        switch (net.spec.act) {
            case kernels::Act::Identity:
                break;
            case kernels::Act::Relu:
                x = b.op("Relu", {x});
                break;
            case kernels::Act::LeakyRelu: {
                const std::string out = b.fresh("LeakyRelu");
                Builder::attr(b.node("LeakyRelu", {x}, out), "alpha", kernels::kLeakySlope);
                x = out;
                break;
            }
            case kernels::Act::Tanh:
                x = b.op("Tanh", {x});
                break;
        }
    }
    return x;
}

// "discrete" (N, D) int64: the first most probable choice of each component
void discrete_part(Builder& b, const std::string& head, const nn::Policy& pol) {
    const nn::ActionLayout& L = pol.lay;
    std::vector<std::string> picks;
    for (int i = 0; i < L.D; i++) {
        const int o = L.logit_off[std::size_t(i)];
        const std::string logits = b.columns(head, o, o + L.K[std::size_t(i)]);
        const std::string p = b.fresh("Softmax");
        Builder::attr(b.node("Softmax", {logits}, p), "axis", std::int64_t(1));
        const std::string pick = b.fresh("ArgMax");
        onnx::NodeProto* n = b.node("ArgMax", {p}, pick);
        Builder::attr(n, "axis", std::int64_t(1));
        Builder::attr(n, "keepdims", std::int64_t(1));
        Builder::attr(n, "select_last_index", std::int64_t(0));
        picks.push_back(pick);
    }
    Builder::attr(b.node("Concat", picks, "discrete"), "axis", std::int64_t(1));
    b.value(b.g_->add_output(), "discrete", onnx::TensorProto_DataType_INT64, L.D);
}

// one head's radial flow stack on z (N, m)
std::string flows(Builder& b, std::string z, const float* params, int N, int m) {
    const std::string eps = b.floats("radial_eps", {float(kernels::kRadialEps)}, {1});
    for (int t = 0; t < N; t++) {
        const float* p = params + std::size_t(t) * (m + 2);
        const float alpha = std::exp(p[m]);
        const float beta = -alpha + std::exp(p[m + 1]);
        const std::string v = b.op("Sub", {z, b.floats("z0", std::vector<float>(p, p + m), {m})});
        const std::string r2 = b.fresh("ReduceSum");
        Builder::attr(b.node("ReduceSum", {b.op("Mul", {v, v}), b.ints("axes", {1})}, r2), "keepdims",
                      std::int64_t(1));
        const std::string r = b.op("Sqrt", {b.op("Add", {r2, eps})});
        const std::string h = b.op("Reciprocal", {b.op("Add", {b.floats("alpha", {alpha}, {1}), r})});
        const std::string bh = b.op("Mul", {b.floats("beta", {beta}, {1}), h});
        z = b.op("Add", {z, b.op("Mul", {bh, v})});
    }
    return z;
}

// "normalized" and "continuous" (N, C): the mean action through the flows, squashed and scaled
void continuous_part(Builder& b, const std::string& head, const nn::PolicyFile& f, const nn::Policy& pol) {
    const nn::ActionLayout& L = pol.lay;
    const int C = L.C, O = f.spec.obs;
    std::string mean = b.columns(head, L.n_logits, L.n_logits + C);
    if (!f.spec.passthrough.empty()) {
        // MP-DQN's frozen passthrough: + atanh(clamp(W obs + b, ±kPassthroughClamp))
        std::vector<float> W(static_cast<std::size_t>(C) * O), bias(static_cast<std::size_t>(C));
        for (int j = 0; j < C; j++) {
            for (int i = 0; i < O; i++)
                W[std::size_t(j) * O + i] = f.spec.passthrough[std::size_t(j) * (O + 1) + i];
            bias[std::size_t(j)] = f.spec.passthrough[std::size_t(j) * (O + 1) + O];
        }
        const std::string u = b.fresh("passthrough");
        Builder::attr(b.node("Gemm", {"obs", b.floats("Wp", W, {C, O}), b.floats("bp", bias, {C})}, u),
                      "transB", std::int64_t(1));
        const float c = float(nn::kPassthroughClamp);
        const std::string clipped = b.op("Clip", {u, b.floats("lo", {-c}, {}), b.floats("hi", {c}, {})});
        mean = b.op("Add", {mean, b.op("Atanh", {clipped})});
    }
    // heads in column order: the flowed ones replaced by their flow stack's output
    std::vector<std::string> pieces;
    int col = 0;
    for (std::size_t h = 0; h < L.heads.size(); h++) {
        const nn::ActionHead& hd = L.heads[h];
        if (hd.col != col) throw std::runtime_error("onnx export: heads are not in column order");
        std::string z = b.columns(mean, hd.col, hd.col + hd.dims);
        if (hd.flows) z = flows(b, z, f.params.data() + pol.flow_off[h], hd.flows, hd.dims);
        pieces.push_back(z);
        col += hd.dims;
    }
    const std::string z = b.fresh("z");
    Builder::attr(b.node("Concat", pieces, z), "axis", std::int64_t(1));
    b.node("Tanh", {z}, "normalized");
    std::vector<float> mid(static_cast<std::size_t>(C)), half(static_cast<std::size_t>(C));
    for (int j = 0; j < C; j++) {
        mid[std::size_t(j)] = (L.hi[std::size_t(j)] + L.lo[std::size_t(j)]) / 2;
        half[std::size_t(j)] = (L.hi[std::size_t(j)] - L.lo[std::size_t(j)]) / 2;
    }
    const std::string a = b.op(
        "Add", {b.op("Mul", {b.floats("half_range", half, {C}), "normalized"}), b.floats("mid", mid, {C})});
    // within the bounds against rounding, as the C API clamps
    b.node("Max", {b.op("Min", {a, b.floats("high", L.hi, {C})}), b.floats("low", L.lo, {C})}, "continuous");
    b.value(b.g_->add_output(), "normalized", onnx::TensorProto_DataType_FLOAT, C);
    b.value(b.g_->add_output(), "continuous", onnx::TensorProto_DataType_FLOAT, C);
}

}  // namespace

std::string policy_to_onnx(const nn::PolicyFile& f) {
    nn::ParamLayout layout;
    const nn::Policy pol = nn::policy_layout(layout, f.spec);
    onnx::ModelProto model;
    model.set_ir_version(onnx::IR_VERSION);
    model.set_producer_name("hsac");
    model.set_producer_version("0.1.0");
    model.set_doc_string("deterministic Hybrid SAC actor for '" + f.env + "' (" +
                         nn::action_space_describe(f.spec.space) + ")");
    onnx::OperatorSetIdProto* opset = model.add_opset_import();
    opset->set_domain("");
    opset->set_version(kOpset);
    auto meta = [&](const std::string& k, const std::string& v) {
        onnx::StringStringEntryProto* e = model.add_metadata_props();
        e->set_key(k);
        e->set_value(v);
    };
    meta("env", f.env);
    meta("obs_size", std::to_string(f.spec.obs));
    meta("action_space", nn::action_space_describe(f.spec.space));
    Builder b(model.mutable_graph());
    b.g_->set_name("hsac_policy");
    b.value(b.g_->add_input(), "obs", onnx::TensorProto_DataType_FLOAT, f.spec.obs);
    const std::string head = torso(b, f, pol);
    if (pol.lay.D > 0) discrete_part(b, head, pol);
    if (pol.lay.C > 0) continuous_part(b, head, f, pol);
    try {
        onnx::checker::check_model(model);
    } catch (const std::exception& e) {
        throw std::runtime_error(std::string("onnx export: the checker refused the graph: ") + e.what());
    }
    std::string out;
    if (!model.SerializeToString(&out)) throw std::runtime_error("onnx export: serialisation failed");
    return out;
}

}  // namespace hsac::exporter
