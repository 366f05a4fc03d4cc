// bench_pinocchio.cpp: Pinocchio in a C++ loop, the reference for `irb140-bench`.
//
// usage: bench_pinocchio MODEL_FILE STATES_FILE SCENARIO_FILE CALLS REPEATS STEPS
// MODEL_FILE is the model pinocchio.buildModelFromUrdf made in Python, written out by
// pinocchio.py (joint types, placements, inertias, tool frame): the wheel ships the
// URDF parser library but not the urdfdom headers that pinocchio/parsers/urdf.hpp needs.
// STATES_FILE holds whitespace-separated rows of 3*nv doubles (q, v, a|tau) — the same states
// the generated C is timed on; SCENARIO_FILE one such row: q0, dq, zeros (see tracking()). For every operation and repeat it prints one line
//   op <name> <ns per call>
// and, for the tracking loop (1 rnea + 4 aba per RK4 step, the scenario of bench_harness.c),
//   run tracking <ns per whole run> <q and v after the run>
// Pinocchio algorithms allocate nothing after Data is built, so this times the algorithms.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/regressor.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>

#include <chrono>
#include <cstdio>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

namespace pin = pinocchio;
using Clock = std::chrono::steady_clock;
using Vec = Eigen::VectorXd;

static double sink = 0.0;  // results feed this, so no call can be optimised away

static double time_ns(long calls, const std::function<void(long)>& body)
{
    const auto t0 = Clock::now();
    for (long i = 0; i < calls; ++i) body(i);
    const auto t1 = Clock::now();
    return std::chrono::duration<double, std::nano>(t1 - t0).count() / double(calls);
}

struct State { Vec q, v, a; };

// MODEL_FILE: "nv", then per joint "type parent R(9, row-major) p(3) mass lever(3) I(9)",
// then "tool parent R(9) p(3)", "gravity g(3)". Types: RX RY RZ PX PY PZ.
static bool read_model(const char* path, pin::Model& model)
{
    std::ifstream in(path);
    int nv = 0;
    if (!(in >> nv) || nv <= 0) return false;
    auto se3 = [&in]() {
        Eigen::Matrix3d R;
        Eigen::Vector3d p;
        for (int i = 0; i < 9; ++i) in >> R(i / 3, i % 3);
        for (int i = 0; i < 3; ++i) in >> p[i];
        return pin::SE3(R, p);
    };
    for (int j = 0; j < nv; ++j) {
        std::string type;
        int parent = 0;
        in >> type >> parent;
        const pin::SE3 placement = se3();
        double mass = 0.0;
        Eigen::Vector3d lever;
        Eigen::Matrix3d I;
        in >> mass;
        for (int i = 0; i < 3; ++i) in >> lever[i];
        for (int i = 0; i < 9; ++i) in >> I(i / 3, i % 3);
        const std::string name = "joint_" + std::to_string(j + 1);
        pin::JointIndex id;
        if (type == "RX") id = model.addJoint(parent, pin::JointModelRX(), placement, name);
        else if (type == "RY") id = model.addJoint(parent, pin::JointModelRY(), placement, name);
        else if (type == "RZ") id = model.addJoint(parent, pin::JointModelRZ(), placement, name);
        else if (type == "PX") id = model.addJoint(parent, pin::JointModelPX(), placement, name);
        else if (type == "PY") id = model.addJoint(parent, pin::JointModelPY(), placement, name);
        else if (type == "PZ") id = model.addJoint(parent, pin::JointModelPZ(), placement, name);
        else return false;
        model.appendBodyToJoint(id, pin::Inertia(mass, lever, I), pin::SE3::Identity());
    }
    std::string word;
    int parent = 0;
    in >> word >> parent;
    const pin::SE3 tool = se3();
    model.addFrame(pin::Frame("tool0", pin::JointIndex(parent), tool, pin::OP_FRAME));
    in >> word >> model.gravity.linear()[0] >> model.gravity.linear()[1]
       >> model.gravity.linear()[2];
    return bool(in);
}

static std::vector<State> read_states(const char* path, int nv)
{
    std::ifstream in(path);
    std::vector<State> out;
    std::vector<double> row(3 * nv);
    while (true) {
        for (auto& x : row) if (!(in >> x)) return out;
        State s{Vec(nv), Vec(nv), Vec(nv)};
        for (int i = 0; i < nv; ++i) {
            s.q[i] = row[i]; s.v[i] = row[nv + i]; s.a[i] = row[2 * nv + i];
        }
        out.push_back(s);
    }
}

// The tracking scenario: quintic rest-to-rest reference from q0 by dq in `duration`,
// tau = rnea(q, v, qdd* - k1 (v - v*) - k0 (q - q*)) held over the step, RK4 with 4 aba.
static double tracking(const pin::Model& model, pin::Data& data, const Vec& q0, const Vec& dq,
                       double duration, long steps, Vec& q, Vec& v)
{
    const double dt = duration / double(steps), k1 = 400.0, k0 = 40.0;
    const int n = model.nv;
    q = q0; v = Vec::Zero(n);
    Vec r(n), rd(n), rdd(n), cmd(n), tau(n), kq[4], kv[4];
    const double stage[4] = {0.0, 0.5, 0.5, 1.0};
    const auto t0 = Clock::now();
    for (long k = 0; k < steps; ++k) {
        const double u = double(k) * dt / duration, u2 = u * u, u3 = u2 * u;
        const double s = u3 * (10.0 - 15.0 * u + 6.0 * u2);
        const double ds = 30.0 * u2 * (1.0 - 2.0 * u + u2) / duration;
        const double dds = 60.0 * u * (1.0 - 3.0 * u + 2.0 * u2) / (duration * duration);
        r = q0 + dq * s; rd = dq * ds; rdd = dq * dds;
        cmd = rdd - k1 * (v - rd) - k0 * (q - r);
        tau = pin::rnea(model, data, q, v, cmd);
        for (int j = 0; j < 4; ++j) {
            const double h = stage[j] * dt;
            const Vec qs = j ? Vec(q + h * kq[j - 1]) : q;
            const Vec vs = j ? Vec(v + h * kv[j - 1]) : v;
            kq[j] = vs;
            kv[j] = pin::aba(model, data, qs, vs, tau);
        }
        q += dt / 6.0 * (kq[0] + 2.0 * kq[1] + 2.0 * kq[2] + kq[3]);
        v += dt / 6.0 * (kv[0] + 2.0 * kv[1] + 2.0 * kv[2] + kv[3]);
    }
    return std::chrono::duration<double, std::nano>(Clock::now() - t0).count();
}

int main(int argc, char** argv)
{
    if (argc != 7) {
        std::fprintf(stderr, "usage: %s MODEL STATES SCENARIO CALLS REPEATS STEPS\n", argv[0]);
        return 2;
    }
    pin::Model model;
    if (!read_model(argv[1], model)) { std::fprintf(stderr, "cannot read the model\n"); return 2; }
    pin::Data data(model);
    const long calls = std::stol(argv[4]), repeats = std::stol(argv[5]);
    const long steps = std::stol(argv[6]);
    const auto states = read_states(argv[2], model.nv);
    const auto scenario = read_states(argv[3], model.nv);
    if (states.empty() || scenario.empty()) { std::fprintf(stderr, "no states read\n"); return 2; }
    const long count = long(states.size());
    const auto tool = model.getFrameId("tool0");
    pin::Data::Matrix6x J(6, model.nv);

    struct Op { const char* name; std::function<void(long)> body; };
    const std::vector<Op> ops = {
        {"fk", [&](long i) {
            const State& s = states[i % count];
            pin::forwardKinematics(model, data, s.q);
            sink += pin::updateFramePlacement(model, data, tool).translation()[0]; }},
        {"jacobian", [&](long i) {
            const State& s = states[i % count];
            J.setZero();
            pin::computeFrameJacobian(model, data, s.q, tool, pin::LOCAL_WORLD_ALIGNED, J);
            sink += J(0, 0); }},
        {"rnea", [&](long i) {
            const State& s = states[i % count];
            sink += pin::rnea(model, data, s.q, s.v, s.a)[0]; }},
        {"mass_matrix", [&](long i) {
            sink += pin::crba(model, data, states[i % count].q)(0, 0); }},
        {"coriolis", [&](long i) {
            const State& s = states[i % count];
            sink += pin::computeCoriolisMatrix(model, data, s.q, s.v)(0, 0); }},
        {"gravity", [&](long i) {
            sink += pin::computeGeneralizedGravity(model, data, states[i % count].q)[0]; }},
        {"nle", [&](long i) {
            const State& s = states[i % count];
            sink += pin::nonLinearEffects(model, data, s.q, s.v)[0]; }},
        {"forward_dynamics", [&](long i) {
            const State& s = states[i % count];
            sink += pin::aba(model, data, s.q, s.v, s.a)[0]; }},
        {"regressor", [&](long i) {  // the 10 inertial columns per joint (ours: 13)
            const State& s = states[i % count];
            sink += pin::computeJointTorqueRegressor(model, data, s.q, s.v, s.a)(0, 0); }},
        {"terms", [&](long i) {  // M, C qd + G and G, as the naive path evaluates them
            const State& s = states[i % count];
            sink += pin::crba(model, data, s.q)(0, 0);
            sink += pin::nonLinearEffects(model, data, s.q, s.v)[0];
            sink += pin::computeGeneralizedGravity(model, data, s.q)[0]; }},
    };
    for (const auto& op : ops) {
        time_ns(calls / 10 + 1, op.body);  // warm-up
        for (long r = 0; r < repeats; ++r) std::printf("op %s %.6g\n", op.name, time_ns(calls, op.body));
    }
    const Vec q0 = scenario[0].q, dq = scenario[0].v;
    Vec q, v;
    const long runs = steps > 0 ? (repeats < 3 ? repeats : 3) + 1 : 0;
    for (long r = 0; r < runs; ++r) {
        const double ns = tracking(model, data, q0, dq, 5.0, steps, q, v);
        if (r == 0) continue;  // warm-up run
        std::printf("run tracking %.9g", ns);
        for (int i = 0; i < model.nv; ++i) std::printf(" %.17g", q[i]);
        for (int i = 0; i < model.nv; ++i) std::printf(" %.17g", v[i]);
        std::printf("\n");
    }
    std::fprintf(stderr, "sink %g\n", sink);
    return 0;
}
