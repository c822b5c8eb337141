// What the Box2D ports (lunar.cpp, walker.cpp) share: their double → float conversions, a clip,
// and the paper's Roboschool presets. Private to envs/ (includes Box2D).
#pragma once

#include <cstdint>

#include <box2d/box2d.h>

namespace hsac::envs::box2d {

// the port's arithmetic is double, Box2D's float (specs/box2d.md §5.3)
inline b2Vec2 vec(double x, double y) {
    return b2Vec2(static_cast<float>(x), static_cast<float>(y));
}

inline double clip(double v, double lo, double hi) {
    return v < lo ? lo : (v > hi ? hi : v);
}

// a dynamic body at (x, y, angle) with one fixture of `shape`: restitution 0, collides with the
// ground only (mask 0x0001); friction as given (Box2D's default 0.2 where the original sets none)
inline b2Body* dynamic_body(b2World& world, double x, double y, double angle, const b2Shape& shape,
                            float density, float friction, std::uint16_t category) {
    b2BodyDef bd;
    bd.type = b2_dynamicBody;
    bd.position = vec(x, y);
    bd.angle = static_cast<float>(angle);
    b2Body* b = world.CreateBody(&bd);
    b2FixtureDef fd;
    fd.shape = &shape;
    fd.density = density;
    fd.friction = friction;
    fd.restitution = 0.0f;
    fd.filter.categoryBits = category;
    fd.filter.maskBits = 0x0001;
    b->CreateFixture(&fd);
    return b;
}

// the convex polygon of n points given in pixels (divided by scale)
template <int N>
b2PolygonShape polygon_px(const double (&px)[N][2], double scale) {
    b2Vec2 pts[N];
    for (int i = 0; i < N; i++) pts[i] = vec(px[i][0] / scale, px[i][1] / scale);
    b2PolygonShape p;
    p.Set(pts, N);
    return p;
}

inline b2PolygonShape box(double hx, double hy) {
    b2PolygonShape b;
    b.SetAsBox(static_cast<float>(hx), static_cast<float>(hy));
    return b;
}

}  // namespace hsac::envs::box2d

// The paper's Roboschool settings (its appendix table): Adam 3e-4, γ 0.99, τ 0.005, buffer 10^6,
// α 0.05 fixed, batch 1024, 0.1 updates per env step; 10^6 env steps (the paper ran 10^7); the three
// policies of its figure, with 2x256 critics in all (its "bigger networks for the two critics").
#define HSAC_BOX2D_PAPER                                                                                     \
    "gamma=0.99 tau=0.005 lr_actor=0.0003 lr_critic=0.0003 grad_clip=0 multipass=false learn_alpha_c=false " \
    "init_alpha_c=0.05 num_envs=1 total_env_steps=1000000 warmup_steps=10000 learning_starts=10000 "         \
    "batch=1024 buffer=1000000 utd=0.1 eval_every=20000 eval_episodes=10 final_eval_episodes=100 "           \
    "eval_envs=10 "
// clang-format off
#define HSAC_BOX2D_PAPER_PRESETS                                                                          \
    {"paper", "the paper's SAC: 2x256 Gaussian, fixed alpha 0.05, batch 1024, 0.1 updates per env step",  \
     HSAC_BOX2D_PAPER "actor_hidden=256,256 critic_hidden=256,256"},                                      \
    {"paper_small", "the paper's SAC with a 2x64 Gaussian policy (critics 2x256)",                        \
     HSAC_BOX2D_PAPER "actor_hidden=64,64 critic_hidden=256,256"},                                        \
    {"paper_nf", "the paper's SAC-NF: a 2x64 policy with 3 radial flows (critics 2x256)",                 \
     HSAC_BOX2D_PAPER "actor_hidden=64,64 critic_hidden=256,256 flows=3"}
// clang-format on
