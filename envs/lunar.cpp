#include "envs/lunar.h"

#include <algorithm>
#include <cmath>

#include <box2d/box2d.h>

#include "envs/box2d_util.h"
#include "envs/registry.h"
#include "envs/rng.h"

namespace hsac::envs {

namespace {

using box2d::clip;
using box2d::vec;

// specs/box2d.md §1 and §2.1 (geometry in pixels, divided by kScale)
constexpr double kFps = 50, kScale = 30.0;
constexpr double kMainPower = 13.0, kSidePower = 0.6, kInitialRandom = 1000.0;
constexpr double kLegAway = 20, kLegDown = 18, kLegW = 2, kLegH = 8, kLegSpringTorque = 40;
constexpr double kSideHeight = 14, kSideAway = 12, kMainY = 4;
constexpr double kViewW = 600, kViewH = 400;
constexpr int kChunks = 11;
constexpr double kW = kViewW / kScale, kH = kViewH / kScale;
constexpr double kHelipadY = kH / 4;
constexpr double kPoly[6][2] = {{-14, +17}, {-17, 0}, {-17, -10}, {+17, -10}, {+17, 0}, {+14, +17}};

}  // namespace

// One env: its world, the bodies the env reads, and the contact flags (plain booleans, §2.4)
struct LunarWorld final : b2ContactListener {
    b2World world{b2Vec2(0.0f, -10.0f)};
    b2Body* moon = nullptr;
    b2Body* lander = nullptr;
    b2Body* legs[2] = {nullptr, nullptr};
    b2RevoluteJoint* joints[2] = {nullptr, nullptr};
    bool game_over = false;
    bool ground_contact[2] = {false, false};
    bool has_prev_shaping = false;
    double prev_shaping = 0;

    LunarWorld() { world.SetContactListener(this); }

    ~LunarWorld() override { world.SetContactListener(nullptr); }

    LunarWorld(const LunarWorld&) = delete;
    LunarWorld& operator=(const LunarWorld&) = delete;

    bool touches(const b2Contact* c, const b2Body* b) const {
        return c->GetFixtureA()->GetBody() == b || c->GetFixtureB()->GetBody() == b;
    }

    void BeginContact(b2Contact* c) override {
        if (touches(c, lander)) game_over = true;
        for (int i = 0; i < 2; i++)
            if (touches(c, legs[i])) ground_contact[i] = true;
    }

    void EndContact(b2Contact* c) override {
        for (int i = 0; i < 2; i++)
            if (touches(c, legs[i])) ground_contact[i] = false;
    }
};

LunarState::LunarState() = default;
LunarState::~LunarState() = default;
LunarState::LunarState(LunarState&&) noexcept = default;
LunarState& LunarState::operator=(LunarState&&) noexcept = default;

template <class Rng>
void lunar_reset(LunarState& s, Rng& rng) {
    // 1. a fresh world (Gymnasium v3 rebuilds it on every reset), its flags cleared
    s.w = std::make_unique<LunarWorld>();
    LunarWorld& e = *s.w;
    // 2. terrain: 12 heights, the pad flattened, smoothed with 0.33 (not 1/3) and Python's wrap at −1
    double height[kChunks + 1];
    for (double& h : height) h = rng.uniform(0, kH / 2);
    double chunk_x[kChunks], smooth_y[kChunks];
    for (int i = 0; i < kChunks; i++) chunk_x[i] = kW / (kChunks - 1) * i;
    for (int i = kChunks / 2 - 2; i <= kChunks / 2 + 2; i++) height[i] = kHelipadY;
    for (int i = 0; i < kChunks; i++)
        smooth_y[i] = 0.33 * (height[i == 0 ? kChunks : i - 1] + height[i] + height[i + 1]);
    // 3. the moon: the bottom edge with default fixture properties, then the 10 terrain edges
    b2BodyDef moon_def;
    e.moon = e.world.CreateBody(&moon_def);
    {
        b2EdgeShape edge;
        edge.SetTwoSided(vec(0, 0), vec(kW, 0));
        b2FixtureDef fd;
        fd.shape = &edge;
        e.moon->CreateFixture(&fd);
    }
    for (int i = 0; i < kChunks - 1; i++) {
        b2EdgeShape edge;
        edge.SetTwoSided(vec(chunk_x[i], smooth_y[i]), vec(chunk_x[i + 1], smooth_y[i + 1]));
        b2FixtureDef fd;
        fd.shape = &edge;
        fd.density = 0.0f;
        fd.friction = 0.1f;
        e.moon->CreateFixture(&fd);
    }
    // 4. the lander
    const double x0 = kViewW / kScale / 2, y0 = kViewH / kScale;
    e.lander =
        box2d::dynamic_body(e.world, x0, y0, 0.0, box2d::polygon_px(kPoly, kScale), 5.0f, 0.1f, 0x0010);
    // 5. the initial push: a force, integrated during the reset's internal step
    const double fx = rng.uniform(-kInitialRandom, kInitialRandom);
    const double fy = rng.uniform(-kInitialRandom, kInitialRandom);
    e.lander->ApplyForceToCenter(vec(fx, fy), true);
    // 7. the legs, i = −1 then +1, placed where the original places them (outside their limits)
    for (int k = 0; k < 2; k++) {
        const int i = k == 0 ? -1 : +1;
        b2Body* leg = box2d::dynamic_body(e.world, x0 - i * kLegAway / kScale, y0, i * 0.05,
                                          box2d::box(kLegW / kScale, kLegH / kScale), 1.0f, 0.2f, 0x0020);
        e.legs[k] = leg;
        b2RevoluteJointDef rjd;
        rjd.bodyA = e.lander;
        rjd.bodyB = leg;
        rjd.localAnchorA = vec(0, 0);
        rjd.localAnchorB = vec(i * kLegAway / kScale, kLegDown / kScale);
        // pybox2d sets it from the bodies when it is not given (§5.1); the C++ default is 0
        rjd.referenceAngle = leg->GetAngle() - e.lander->GetAngle();
        rjd.enableMotor = true;
        rjd.enableLimit = true;
        rjd.maxMotorTorque = static_cast<float>(kLegSpringTorque);
        rjd.motorSpeed = static_cast<float>(+0.3 * i);
        rjd.lowerAngle = static_cast<float>(i == -1 ? +0.9 - 0.5 : -0.9);
        rjd.upperAngle = static_cast<float>(i == -1 ? +0.9 : -0.9 + 0.5);
        e.joints[k] = static_cast<b2RevoluteJoint*>(e.world.CreateJoint(&rjd));
    }
    // 8. the internal step with the zero action (sets prev_shaping; its reward is dropped)
    const double zero[2] = {0.0, 0.0};
    lunar_step(s, rng, zero);
}

void lunar_observe_double(double* o, const LunarState& s) {
    const LunarWorld& e = *s.w;
    const b2Vec2 pos = e.lander->GetPosition();
    const b2Vec2 vel = e.lander->GetLinearVelocity();
    o[0] = (double(pos.x) - kViewW / kScale / 2) / (kViewW / kScale / 2);
    o[1] = (double(pos.y) - (kHelipadY + kLegDown / kScale)) / (kViewH / kScale / 2);
    o[2] = double(vel.x) * (kViewW / kScale / 2) / kFps;
    o[3] = double(vel.y) * (kViewH / kScale / 2) / kFps;
    o[4] = double(e.lander->GetAngle());
    o[5] = 20.0 * double(e.lander->GetAngularVelocity()) / kFps;
    o[6] = e.ground_contact[0] ? 1.0 : 0.0;
    o[7] = e.ground_contact[1] ? 1.0 : 0.0;
}

void lunar_observe(float* obs, const LunarState& s) {
    double o[kLunarObsDim];
    lunar_observe_double(o, s);
    for (int i = 0; i < kLunarObsDim; i++) obs[i] = static_cast<float>(o[i]);
}

template <class Rng>
LunarStepResult lunar_step(LunarState& s, Rng& rng, const double* action) {
    LunarWorld& e = *s.w;
    const double a_main = clip(action[0], -1, +1), a_lat = clip(action[1], -1, +1);
    // orientation before the step; both dispersion draws are made whatever fires
    const double angle = double(e.lander->GetAngle());
    const double tip[2] = {std::sin(angle), std::cos(angle)};
    const double side[2] = {-tip[1], tip[0]};
    const double d0 = rng.uniform(-1.0, +1.0) / kScale;
    const double d1 = rng.uniform(-1.0, +1.0) / kScale;
    double m_power = 0.0;
    if (a_main > 0.0) {
        m_power = (clip(a_main, 0.0, 1.0) + 1.0) * 0.5;
        const double ox = tip[0] * (kMainY / kScale + 2 * d0) + side[0] * d1;
        const double oy = -tip[1] * (kMainY / kScale + 2 * d0) - side[1] * d1;
        const b2Vec2 pos = e.lander->GetPosition();
        e.lander->ApplyLinearImpulse(vec(-ox * kMainPower * m_power, -oy * kMainPower * m_power),
                                     vec(double(pos.x) + ox, double(pos.y) + oy), true);
    }
    double s_power = 0.0;
    if (std::abs(a_lat) > 0.5) {
        const double direction = a_lat > 0 ? 1.0 : -1.0;
        s_power = clip(std::abs(a_lat), 0.5, 1.0);
        const double ox = tip[0] * d0 + side[0] * (3 * d1 + direction * kSideAway / kScale);
        const double oy = -tip[1] * d0 - side[1] * (3 * d1 + direction * kSideAway / kScale);
        const b2Vec2 pos = e.lander->GetPosition();
        // 17 where 14 was presumably meant (the original's quirk, kept)
        e.lander->ApplyLinearImpulse(vec(-ox * kSidePower * s_power, -oy * kSidePower * s_power),
                                     vec(double(pos.x) + ox - tip[0] * 17 / kScale,
                                         double(pos.y) + oy + tip[1] * kSideHeight / kScale),
                                     true);
    }
    e.world.Step(static_cast<float>(1.0 / kFps), 6 * 30, 2 * 30);
    double st[kLunarObsDim];
    lunar_observe_double(st, s);
    const double shaping = -100 * std::sqrt(st[0] * st[0] + st[1] * st[1]) -
                           100 * std::sqrt(st[2] * st[2] + st[3] * st[3]) - 100 * std::abs(st[4]) +
                           10 * st[6] + 10 * st[7];
    double reward = 0;
    if (e.has_prev_shaping) reward = shaping - e.prev_shaping;
    e.prev_shaping = shaping;
    e.has_prev_shaping = true;
    reward -= m_power * 0.30;
    reward -= s_power * 0.03;
    LunarStepResult r{reward, false, false, m_power, s_power};
    if (e.game_over || std::abs(st[0]) >= 1.0) {
        r.terminated = true;
        r.reward = -100;
    }
    if (!e.lander->IsAwake()) {
        r.terminated = true;
        r.landed = true;
        r.reward = +100;
    }
    return r;
}

void lunar_heuristic(double* action, const float* obs) {
    double s[kLunarObsDim];
    for (int i = 0; i < kLunarObsDim; i++) s[i] = double(obs[i]);
    double angle_targ = s[0] * 0.5 + s[2] * 1.0;  // point towards the centre
    angle_targ = clip(angle_targ, -0.4, 0.4);
    const double hover_targ = 0.55 * std::abs(s[0]);  // height proportional to the horizontal offset
    double angle_todo = (angle_targ - s[4]) * 0.5 - s[5] * 1.0;
    double hover_todo = (hover_targ - s[1]) * 0.5 - s[3] * 0.5;
    if (s[6] != 0 || s[7] != 0) {  // a leg on the ground: only damp the fall
        angle_todo = 0;
        hover_todo = -s[3] * 0.5;
    }
    action[0] = clip(hover_todo * 20 - 1, -1, +1);
    action[1] = clip(-angle_todo * 20, -1, +1);
}

LunarFacts lunar_facts(const LunarState& s) {
    const LunarWorld& e = *s.w;
    LunarFacts f{};
    f.lander_mass = double(e.lander->GetMass());
    f.lander_inertia = double(e.lander->GetInertia());
    f.lander_cx = double(e.lander->GetLocalCenter().x);
    f.lander_cy = double(e.lander->GetLocalCenter().y);
    for (int k = 0; k < 2; k++) {
        f.leg_mass[k] = double(e.legs[k]->GetMass());
        f.leg_inertia[k] = double(e.legs[k]->GetInertia());
        f.reference_angle[k] = double(e.joints[k]->GetReferenceAngle());
        f.lower[k] = double(e.joints[k]->GetLowerLimit());
        f.upper[k] = double(e.joints[k]->GetUpperLimit());
    }
    f.moon_fixtures = 0;
    for (const b2Fixture* fx = e.moon->GetFixtureList(); fx; fx = fx->GetNext()) f.moon_fixtures++;
    f.lander_awake = e.lander->IsAwake();
    return f;
}

#define HSAC_LUNAR_INSTANTIATE(R)                  \
    template void lunar_reset<R>(LunarState&, R&); \
    template LunarStepResult lunar_step<R>(LunarState&, R&, const double*);
HSAC_LUNAR_INSTANTIATE(StreamRng)
HSAC_LUNAR_INSTANTIATE(ReplayRng)
HSAC_LUNAR_INSTANTIATE(MidpointRng)
#undef HSAC_LUNAR_INSTANTIATE

HSAC_ENV_BATCH_INSTANTIATE(LunarTask, StreamRng)

namespace {

// the heuristic controller behind `hsac rollout --policy heuristic` (stateless; learner units = env
// units here)
void lunar_heuristic_act(void*, std::int32_t* discrete, float* params, const float* obs) {
    discrete[0] = 0;
    double a[2];
    lunar_heuristic(a, obs);
    params[0] = static_cast<float>(a[0]);
    params[1] = static_cast<float>(a[1]);
}

constexpr EnvHeuristic kLunarHeuristic = {[](void*) {}, &lunar_heuristic_act};

// rl-baselines3-zoo's SAC settings for LunarLanderContinuous (specs/box2d.md §6.2): 500k env steps,
// one update per step after 10,000 random steps, batch 256, γ 0.99, τ 0.01, Adam 7.3e-4 (the zoo
// decays it linearly to 0; held constant here), learned temperature from 1 with target −dim(A);
// "default" is the same on 2x256 networks, "zoo" on the zoo's 400x300
#define HSAC_LUNAR_ZOO                                                                                     \
    "gamma=0.99 tau=0.01 lr_actor=0.00073 lr_critic=0.00073 lr_alpha=0.00073 grad_clip=0 multipass=false " \
    "init_alpha_c=1 target_entropy_c=1 num_envs=1 total_env_steps=500000 warmup_steps=10000 "              \
    "learning_starts=10000 batch=256 buffer=1000000 eval_every=10000 eval_episodes=10 "                    \
    "final_eval_episodes=100 eval_envs=10 "
constexpr EnvPreset kLunarPresets[] = {
    {"default", "the zoo's SAC settings on 2x256 networks: 500,000 env steps, batch 256",
     HSAC_LUNAR_ZOO "actor_hidden=256,256 critic_hidden=256,256"},
    {"zoo", "rl-baselines3-zoo's SAC: 400x300 networks, 500,000 env steps, batch 256",
     HSAC_LUNAR_ZOO "actor_hidden=400,300 critic_hidden=400,300"},
    HSAC_BOX2D_PAPER_PRESETS,
};
#undef HSAC_LUNAR_ZOO

}  // namespace

const EnvInfo& lunar_env_info() {
    static const EnvInfo info = {
        "lunar",
        "LunarLanderContinuous-v3 (Gymnasium 1.4.0 on Box2D 2.4.1): land on the pad, "
        "main and side engines",
        &kLunarSpec,
        1.0,
        "P(landed)",
        kLunarPresets,
        std::nullopt,
        {},
        &any_batch_create<LunarTask>,
        &kLunarHeuristic};
    return info;
}

}  // namespace hsac::envs
