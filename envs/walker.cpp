#include "envs/walker.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <new>

#include <box2d/box2d.h>

#include "envs/box2d_util.h"
#include "envs/registry.h"
#include "envs/rng.h"

namespace hsac::envs {

namespace {

using box2d::clip;
using box2d::vec;

// specs/box2d.md §3.1
constexpr double kFps = 50, kScale = 30.0;
constexpr double kMotorsTorque = 80, kSpeedHip = 4, kSpeedKnee = 6;
constexpr double kLidarRange = 160 / kScale;
constexpr double kInitialRandom = 5;
constexpr double kHullPoly[5][2] = {{-30, +9}, {+6, +9}, {+34, +1}, {+34, -8}, {-30, -8}};
constexpr double kLegDown = -8 / kScale;
constexpr double kLegW = 8 / kScale, kLegH = 34 / kScale;
constexpr double kViewW = 600, kViewH = 400;
constexpr double kTerrainStep = 14 / kScale;
constexpr int kTerrainLength = 200, kTerrainGrass = 10, kTerrainStartpad = 20;
constexpr double kTerrainHeight = kViewH / kScale / 4;
constexpr double kFriction = 2.5;
constexpr int kLidar = 10;

inline double sign(double v) {
    return v > 0 ? 1.0 : (v < 0 ? -1.0 : 0.0);
}

// the closest hit of category 1 along the ray (v3's callback: it clips the ray to each hit)
struct Lidar final : b2RayCastCallback {
    float fraction = 1.0f;

    float ReportFixture(b2Fixture* f, const b2Vec2&, const b2Vec2&, float frac) override {
        if ((f->GetFilterData().categoryBits & 1) == 0) return -1;
        fraction = frac;
        return frac;
    }
};

}  // namespace

struct WalkerWorld final : b2ContactListener {
    b2World world{b2Vec2(0.0f, -10.0f)};
    b2Body* hull = nullptr;
    b2Body* legs[4] = {};  // upper −1, lower −1, upper +1, lower +1
    b2RevoluteJoint* joints[4] = {};
    bool game_over = false;
    bool ground_contact[4] = {};  // only the lower legs' (1, 3) are set
    bool has_prev_shaping = false;
    double prev_shaping = 0;
    float lidar[kLidar] = {};
    int terrain_bodies = 0;
    double terrain_end_x = 0;

    WalkerWorld() { world.SetContactListener(this); }

    ~WalkerWorld() override { world.SetContactListener(nullptr); }

    WalkerWorld(const WalkerWorld&) = delete;
    WalkerWorld& operator=(const WalkerWorld&) = delete;

    static bool touches(const b2Contact* c, const b2Body* b) {
        return c->GetFixtureA()->GetBody() == b || c->GetFixtureB()->GetBody() == b;
    }

    void BeginContact(b2Contact* c) override {
        if (touches(c, hull)) game_over = true;
        for (int k : {1, 3})
            if (touches(c, legs[k])) ground_contact[k] = true;
    }

    void EndContact(b2Contact* c) override {
        for (int k : {1, 3})
            if (touches(c, legs[k])) ground_contact[k] = false;
    }

    // a static body at the origin with one polygon (Set builds the CCW hull), friction 2.5
    void obstacle(const double (&p)[4][2]) {
        b2BodyDef bd;
        b2Body* b = world.CreateBody(&bd);
        b2Vec2 v[4];
        for (int i = 0; i < 4; i++) v[i] = vec(p[i][0], p[i][1]);
        b2PolygonShape poly;
        poly.Set(v, 4);
        b2FixtureDef fd;
        fd.shape = &poly;
        fd.friction = static_cast<float>(kFriction);
        b->CreateFixture(&fd);
        terrain_bodies++;
    }
};

WalkerState::WalkerState() = default;
WalkerState::~WalkerState() = default;
WalkerState::WalkerState(WalkerState&&) noexcept = default;
WalkerState& WalkerState::operator=(WalkerState&&) noexcept = default;

namespace {

// §3.3: the terrain state machine (obstacle polygons created as it goes), then one edge body per
// segment in increasing x
template <class Rng>
void generate_terrain(WalkerWorld& e, Rng& rng, bool hardcore) {
    enum { kGrass = 0, kStump = 1, kStairs = 2, kPit = 3, kStates = 4 };

    constexpr double TS = kTerrainStep;
    int state = kGrass;
    double velocity = 0.0, y = kTerrainHeight;
    std::int64_t counter = kTerrainStartpad;
    bool oneshot = false;
    std::int64_t stair_steps = 0, stair_width = 0, stair_height = 0;
    double original_y = 0;
    double tx[kTerrainLength], ty[kTerrainLength];
    for (int i = 0; i < kTerrainLength; i++) {
        const double x = i * TS;
        tx[i] = x;
        if (state == kGrass && !oneshot) {
            velocity = 0.8 * velocity + 0.01 * sign(kTerrainHeight - y);
            if (i > kTerrainStartpad) velocity += rng.uniform(-1, 1) / kScale;
            y += velocity;
        } else if (state == kPit && oneshot) {
            counter = rng.integers(3, 5);
            const double poly[4][2] = {{x, y}, {x + TS, y}, {x + TS, y - 4 * TS}, {x, y - 4 * TS}};
            e.obstacle(poly);
            double shifted[4][2];
            for (int k = 0; k < 4; k++) {
                shifted[k][0] = poly[k][0] + TS * double(counter);
                shifted[k][1] = poly[k][1];
            }
            e.obstacle(shifted);
            counter += 2;
            original_y = y;
        } else if (state == kPit && !oneshot) {
            y = original_y;
            if (counter > 1) y -= 4 * TS;
        } else if (state == kStump && oneshot) {
            counter = rng.integers(1, 3);
            const double c = double(counter);
            const double poly[4][2] = {{x, y}, {x + c * TS, y}, {x + c * TS, y + c * TS}, {x, y + c * TS}};
            e.obstacle(poly);
        } else if (state == kStairs && oneshot) {
            stair_height = rng.random_sample() > 0.5 ? 1 : -1;
            stair_width = rng.integers(4, 5);
            stair_steps = rng.integers(3, 5);
            original_y = y;
            const double w = double(stair_width), h = double(stair_height);
            for (std::int64_t si = 0; si < stair_steps; si++) {
                const double sd = double(si);
                const double poly[4][2] = {{x + (sd * w) * TS, y + (sd * h) * TS},
                                           {x + ((1 + sd) * w) * TS, y + (sd * h) * TS},
                                           {x + ((1 + sd) * w) * TS, y + (-1 + sd * h) * TS},
                                           {x + (sd * w) * TS, y + (-1 + sd * h) * TS}};
                e.obstacle(poly);
            }
            counter = stair_steps * stair_width;
        } else if (state == kStairs && !oneshot) {
            const double sv = double(stair_steps * stair_width - counter - stair_height);
            const double n = sv / double(stair_width);
            y = original_y + (n * double(stair_height)) * TS;
        }
        oneshot = false;
        ty[i] = y;
        counter -= 1;
        if (counter == 0) {
            counter = rng.integers(kTerrainGrass / 2, kTerrainGrass);
            if (state == kGrass && hardcore)
                state = static_cast<int>(rng.integers(1, kStates));
            else
                state = kGrass;
            oneshot = true;
        }
    }
    for (int i = 0; i < kTerrainLength - 1; i++) {
        b2BodyDef bd;
        b2Body* b = e.world.CreateBody(&bd);
        b2EdgeShape edge;
        edge.SetTwoSided(vec(tx[i], ty[i]), vec(tx[i + 1], ty[i + 1]));
        b2FixtureDef fd;
        fd.shape = &edge;
        fd.friction = static_cast<float>(kFriction);
        fd.filter.categoryBits = 0x0001;
        b->CreateFixture(&fd);
        e.terrain_bodies++;
    }
    e.terrain_end_x = tx[kTerrainLength - 1];
}

// §3.4: the clouds are drawn only, but their 110 draws keep the stream aligned with the original
template <class Rng>
void consume_cloud_draws(Rng& rng) {
    for (int i = 0; i < kTerrainLength / 20; i++) {
        rng.uniform(0, kTerrainLength);
        for (int a = 0; a < 5; a++) {
            rng.uniform(0, 5 * kTerrainStep);
            rng.uniform(0, 5 * kTerrainStep);
        }
    }
}

// the walker's legs: density 1, Box2D's default friction 0.2, category 0x0020
b2Body* dynamic_box(b2World& world, double x, double y, double angle, double hx, double hy) {
    return box2d::dynamic_body(world, x, y, angle, box2d::box(hx, hy), 1.0f, 0.2f, 0x0020);
}

b2RevoluteJoint* joint(b2World& world, b2Body* a, b2Body* b, double ay, double by, double speed, double lo,
                       double hi) {
    b2RevoluteJointDef rjd;
    rjd.bodyA = a;
    rjd.bodyB = b;
    rjd.localAnchorA = vec(0, ay);
    rjd.localAnchorB = vec(0, by);
    rjd.referenceAngle = b->GetAngle() - a->GetAngle();  // pybox2d's implicit value (§5.1)
    rjd.enableMotor = true;
    rjd.enableLimit = true;
    rjd.maxMotorTorque = static_cast<float>(kMotorsTorque);
    rjd.motorSpeed = static_cast<float>(speed);
    rjd.lowerAngle = static_cast<float>(lo);
    rjd.upperAngle = static_cast<float>(hi);
    return static_cast<b2RevoluteJoint*>(world.CreateJoint(&rjd));
}

}  // namespace

template <class Rng>
void walker_reset(WalkerState& s, Rng& rng, bool hardcore) {
    s.w = std::make_unique<WalkerWorld>();
    WalkerWorld& e = *s.w;
    generate_terrain(e, rng, hardcore);
    consume_cloud_draws(rng);
    const double init_x = kTerrainStep * kTerrainStartpad / 2, init_y = kTerrainHeight + 2 * kLegH;
    e.hull = box2d::dynamic_body(e.world, init_x, init_y, 0.0, box2d::polygon_px(kHullPoly, kScale), 5.0f,
                                 0.1f, 0x0020);
    e.hull->ApplyForceToCenter(vec(rng.uniform(-kInitialRandom, kInitialRandom), 0), true);
    for (int k = 0; k < 2; k++) {
        const int i = k == 0 ? -1 : +1;
        b2Body* upper =
            dynamic_box(e.world, init_x, init_y - kLegH / 2 - kLegDown, i * 0.05, kLegW / 2, kLegH / 2);
        e.joints[2 * k] = joint(e.world, e.hull, upper, kLegDown, kLegH / 2, i, -0.8, 1.1);
        b2Body* lower = dynamic_box(e.world, init_x, init_y - kLegH * 3 / 2 - kLegDown, i * 0.05,
                                    0.8 * kLegW / 2, kLegH / 2);
        e.joints[2 * k + 1] = joint(e.world, upper, lower, -kLegH / 2, kLegH / 2, 1, -1.6, -0.1);
        e.legs[2 * k] = upper;
        e.legs[2 * k + 1] = lower;
    }
    const double zero[4] = {0, 0, 0, 0};
    walker_step(s, zero);
}

void walker_observe_double(double* o, const WalkerState& s) {
    const WalkerWorld& e = *s.w;
    const b2Vec2 vel = e.hull->GetLinearVelocity();
    o[0] = double(e.hull->GetAngle());
    o[1] = 2.0 * double(e.hull->GetAngularVelocity()) / kFps;
    o[2] = 0.3 * double(vel.x) * (kViewW / kScale) / kFps;
    o[3] = 0.3 * double(vel.y) * (kViewH / kScale) / kFps;
    for (int k = 0; k < 2; k++) {
        double* b = o + 4 + 5 * k;
        b[0] = double(e.joints[2 * k]->GetJointAngle());
        b[1] = double(e.joints[2 * k]->GetJointSpeed()) / kSpeedHip;
        b[2] = double(e.joints[2 * k + 1]->GetJointAngle()) + 1.0;
        b[3] = double(e.joints[2 * k + 1]->GetJointSpeed()) / kSpeedKnee;
        b[4] = e.ground_contact[2 * k + 1] ? 1.0 : 0.0;
    }
    for (int k = 0; k < kLidar; k++) o[14 + k] = double(e.lidar[k]);
}

void walker_observe(float* obs, const WalkerState& s) {
    double o[kWalkerObsDim];
    walker_observe_double(o, s);
    for (int i = 0; i < kWalkerObsDim; i++) obs[i] = static_cast<float>(o[i]);
}

WalkerStepResult walker_step(WalkerState& s, const double* action) {
    WalkerWorld& e = *s.w;
    for (int j = 0; j < 4; j++) {
        const double speed = (j % 2 == 0) ? kSpeedHip : kSpeedKnee;
        e.joints[j]->SetMotorSpeed(static_cast<float>(speed * sign(action[j])));
        e.joints[j]->SetMaxMotorTorque(static_cast<float>(kMotorsTorque * clip(std::abs(action[j]), 0, 1)));
    }
    e.world.Step(static_cast<float>(1.0 / kFps), 6 * 30, 2 * 30);
    const b2Vec2 pos = e.hull->GetPosition();
    for (int k = 0; k < kLidar; k++) {
        Lidar cb;
        const b2Vec2 p2 = vec(double(pos.x) + std::sin(1.5 * k / 10.0) * kLidarRange,
                              double(pos.y) - std::cos(1.5 * k / 10.0) * kLidarRange);
        e.world.RayCast(&cb, pos, p2);
        e.lidar[k] = cb.fraction;
    }
    const double angle = double(e.hull->GetAngle());
    double shaping = 130 * double(pos.x) / kScale;
    shaping -= 5.0 * std::abs(angle);
    double reward = 0;
    if (e.has_prev_shaping) reward = shaping - e.prev_shaping;
    e.prev_shaping = shaping;
    e.has_prev_shaping = true;
    for (int j = 0; j < 4; j++) reward -= 0.00035 * kMotorsTorque * clip(std::abs(action[j]), 0, 1);
    WalkerStepResult r{reward, false, false};
    if (e.game_over || double(pos.x) < 0) {
        r.reward = -100;
        r.terminated = true;
    }
    if (double(pos.x) > (kTerrainLength - kTerrainGrass) * kTerrainStep) {
        r.terminated = true;
        r.finished = true;
    }
    return r;
}

void walker_heuristic(WalkerHeuristic& h, double* action, const float* obs) {
    constexpr double kSpeed = 0.29, kSupportKneeAngle = 0.1;
    double s[kWalkerObsDim];
    for (int i = 0; i < kWalkerObsDim; i++) s[i] = double(obs[i]);
    const int mb = 4 + 5 * h.moving_leg, sb = 4 + 5 * h.supporting_leg;
    // targets: NaN = none (Python's None; a target of exactly 0 also counts as none, its truthiness)
    double hip_targ[2] = {NAN, NAN}, knee_targ[2] = {NAN, NAN};
    double hip_todo[2] = {0, 0}, knee_todo[2] = {0, 0};
    const int moving = h.moving_leg, supporting = h.supporting_leg;
    if (h.state == 1) {
        hip_targ[moving] = 1.1;
        knee_targ[moving] = -0.6;
        h.ska += 0.03;
        if (s[2] > kSpeed) h.ska += 0.03;
        h.ska = std::min(h.ska, kSupportKneeAngle);
        knee_targ[supporting] = h.ska;
        if (s[sb + 0] < 0.10) h.state = 2;
    }
    if (h.state == 2) {
        hip_targ[moving] = 0.1;
        knee_targ[moving] = kSupportKneeAngle;
        knee_targ[supporting] = h.ska;
        if (s[mb + 4] != 0) {
            h.state = 3;
            h.ska = std::min(s[mb + 2], kSupportKneeAngle);
        }
    }
    if (h.state == 3) {
        knee_targ[moving] = h.ska;
        knee_targ[supporting] = 1.0;
        if (s[sb + 2] > 0.88 || s[2] > 1.2 * kSpeed) {
            h.state = 1;
            h.moving_leg = 1 - h.moving_leg;
            h.supporting_leg = 1 - h.moving_leg;
        }
    }
    for (int j = 0; j < 2; j++) {
        const int b = 4 + 5 * j;
        if (!std::isnan(hip_targ[j]) && hip_targ[j] != 0)
            hip_todo[j] = 0.9 * (hip_targ[j] - s[b]) - 0.25 * s[b + 1];
        if (!std::isnan(knee_targ[j]) && knee_targ[j] != 0)
            knee_todo[j] = 4.0 * (knee_targ[j] - s[b + 2]) - 0.25 * s[b + 3];
    }
    for (int j = 0; j < 2; j++) {
        hip_todo[j] -= 0.9 * (0 - s[0]) - 1.5 * s[1];  // PID to keep the head level
        knee_todo[j] -= 15.0 * s[3];                   // vertical speed, to damp oscillations
    }
    const double a[4] = {hip_todo[0], knee_todo[0], hip_todo[1], knee_todo[1]};
    for (int j = 0; j < 4; j++) action[j] = clip(0.5 * a[j], -1.0, 1.0);
}

WalkerFacts walker_facts(const WalkerState& s) {
    const WalkerWorld& e = *s.w;
    WalkerFacts f{};
    f.hull_mass = double(e.hull->GetMass());
    f.hull_inertia = double(e.hull->GetInertia());
    f.hull_cx = double(e.hull->GetLocalCenter().x);
    f.hull_cy = double(e.hull->GetLocalCenter().y);
    f.upper_mass = double(e.legs[0]->GetMass());
    f.upper_inertia = double(e.legs[0]->GetInertia());
    f.lower_mass = double(e.legs[1]->GetMass());
    f.lower_inertia = double(e.legs[1]->GetInertia());
    for (int j = 0; j < 4; j++) f.reference_angle[j] = double(e.joints[j]->GetReferenceAngle());
    f.terrain_bodies = e.terrain_bodies;
    f.terrain_end_x = e.terrain_end_x;
    return f;
}

template void walker_reset<StreamRng>(WalkerState&, StreamRng&, bool);
template void walker_reset<ReplayRng>(WalkerState&, ReplayRng&, bool);
template void walker_reset<MidpointRng>(WalkerState&, MidpointRng&, bool);

HSAC_ENV_BATCH_INSTANTIATE(WalkerTask, StreamRng)
HSAC_ENV_BATCH_INSTANTIATE(WalkerHardcoreTask, StreamRng)

namespace {

// `hsac rollout --policy heuristic`: the source's protocol, the zero action first, then the gait
// machine on each new observation
struct HeuristicSlot {
    WalkerHeuristic h;
    bool first;
};

static_assert(sizeof(HeuristicSlot) <= kHeuristicStateBytes);

void walker_heuristic_begin(void* st) {
    ::new (st) HeuristicSlot{WalkerHeuristic{}, true};
}

void walker_heuristic_act(void* st, std::int32_t* discrete, float* params, const float* obs) {
    HeuristicSlot& slot = *static_cast<HeuristicSlot*>(st);
    discrete[0] = 0;
    double a[4] = {0, 0, 0, 0};
    if (slot.first)
        slot.first = false;
    else
        walker_heuristic(slot.h, a, obs);
    for (int j = 0; j < 4; j++) params[j] = static_cast<float>(a[j]);
}

constexpr EnvHeuristic kWalkerHeuristic = {&walker_heuristic_begin, &walker_heuristic_act};

// rl-baselines3-zoo's SAC settings for BipedalWalker-v3 (specs/box2d.md §6.2): 500k env steps, 64
// updates every 64 steps (utd 1), batch 256, γ 0.98, τ 0.02, Adam 7.3e-4, buffer 300k, 10,000 random
// steps (the zoo's gSDE exploration is not implemented: plain Gaussian SAC)
#define HSAC_WALKER_ZOO                                                                                    \
    "gamma=0.98 tau=0.02 lr_actor=0.00073 lr_critic=0.00073 lr_alpha=0.00073 grad_clip=0 multipass=false " \
    "init_alpha_c=1 target_entropy_c=1 num_envs=1 total_env_steps=500000 warmup_steps=10000 "              \
    "learning_starts=10000 batch=256 buffer=300000 eval_every=20000 eval_episodes=5 "                      \
    "final_eval_episodes=50 eval_envs=10 "
constexpr EnvPreset kWalkerPresets[] = {
    {"default", "the zoo's SAC settings on 2x256 networks: 500,000 env steps, batch 256",
     HSAC_WALKER_ZOO "actor_hidden=256,256 critic_hidden=256,256"},
    {"zoo", "rl-baselines3-zoo's SAC: 400x300 networks, 500,000 env steps, batch 256",
     HSAC_WALKER_ZOO "actor_hidden=400,300 critic_hidden=400,300"},
    HSAC_BOX2D_PAPER_PRESETS,
};
#undef HSAC_WALKER_ZOO

}  // namespace

const EnvInfo& walker_env_info() {
    static const EnvInfo info = {
        "walker",
        "BipedalWalker-v3 (Gymnasium 1.4.0 on Box2D 2.4.1): walk the course, 4 motors",
        &kWalkerSpec,
        1.0,
        "P(finished)",
        kWalkerPresets,
        std::nullopt,
        {},
        &any_batch_create<WalkerTask>,
        &kWalkerHeuristic};
    return info;
}

const EnvInfo& walker_hardcore_env_info() {
    static const EnvInfo info = {"walker_hardcore",
                                 "BipedalWalkerHardcore-v3: the walker's course with stumps, stairs and pits",
                                 &kWalkerHardcoreSpec,
                                 1.0,
                                 "P(finished)",
                                 kWalkerPresets,
                                 std::nullopt,
                                 {},
                                 &any_batch_create<WalkerHardcoreTask>,
                                 &kWalkerHeuristic};
    return info;
}

}  // namespace hsac::envs
