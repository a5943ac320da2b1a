// Pinocchio (C++) on any gen-rp robot: crba + nonLinearEffects, aba, rnea,
// framesForwardKinematics + computeFrameJacobian at the tip frame, computeGeneralizedGravity,
// computeRNEADerivatives (dtau/dq, dtau/dv and M) and computeABADerivatives (ddq, ddq/dq, ddq/dv,
// Minv; issue 17); ns per call,
// best of several runs, the same loop and states as bench_rp.c (timing.h).
// The robot comes from a text file that bench/harness.py writes from
// gen_rp.pin_reference.build_model(p), so it is the model the tests check:
//   K (joints), then per joint: RZ|PX parent R[9] p[3] mass lever[3] inertia[9], then gravity[3],
//   then the tip frame (O_{n+1}): parent R[9] p[3].
// The state file is in Pinocchio's coordinate order.
// Usage: bench_pin MODEL STATES [RUNS TARGET_MS | check [STATE]]
#include <cstdio>
#include <string>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/rnea-derivatives.hpp>
#include <pinocchio/algorithm/aba-derivatives.hpp>

#include "timing.h"

namespace pin = pinocchio;

static pin::Model read_model(const char *path)
{
    pin::Model model;
    FILE *f = std::fopen(path, "r");
    if (!f) bench_die("cannot open the model file");
    int K = 0;
    if (std::fscanf(f, "%d", &K) != 1 || K < 1) bench_die("bad model file");
    for (int j = 0; j < K; ++j) {
        char kind[8];
        int parent;
        double v[25];
        if (std::fscanf(f, "%7s %d", kind, &parent) != 2) bench_die("bad joint line");
        for (double &x : v)
            if (std::fscanf(f, "%lf", &x) != 1) bench_die("short joint line");
        Eigen::Matrix3d R, I3;
        R << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
        Eigen::Vector3d p(v[9], v[10], v[11]), c(v[13], v[14], v[15]);
        I3 << v[16], v[17], v[18], v[19], v[20], v[21], v[22], v[23], v[24];
        pin::JointIndex id;
        if (std::string(kind) == "RZ")
            id = model.addJoint(parent, pin::JointModelRZ(), pin::SE3(R, p), "J" + std::to_string(j));
        else if (std::string(kind) == "PX")
            id = model.addJoint(parent, pin::JointModelPX(), pin::SE3(R, p), "J" + std::to_string(j));
        else
            bench_die("unknown joint type");
        model.appendBodyToJoint(id, pin::Inertia(v[12], c, I3), pin::SE3::Identity());
    }
    Eigen::Vector3d g;
    if (std::fscanf(f, "%lf %lf %lf", &g[0], &g[1], &g[2]) != 3) bench_die("no gravity");
    model.gravity.linear(g);
    int parent;
    double v[12];
    if (std::fscanf(f, "%d", &parent) != 1) bench_die("no tip frame");
    for (double &x : v)
        if (std::fscanf(f, "%lf", &x) != 1) bench_die("short tip frame line");
    Eigen::Matrix3d R;
    R << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
    model.addFrame(pin::Frame("tip", parent, pin::SE3(R, Eigen::Vector3d(v[9], v[10], v[11])),
                              pin::FrameType::OP_FRAME));
    std::fclose(f);
    return model;
}

int main(int argc, char **argv)
{
    if (argc < 3) bench_die("usage: bench_pin MODEL STATES [RUNS TARGET_MS | check [STATE]]");
    pin::Model model = read_model(argv[1]);
    bench_cfg cfg;
    bench_states st;
    bench_args(argc - 1, argv + 1, &cfg, &st);
    const int N = st.N;
    if (N != model.nv) bench_die("the state file is for another robot");
    pin::Data data(model);
    const pin::FrameIndex tip = model.getFrameId("tip");
    pin::Data::Matrix6x J(pin::Data::Matrix6x::Zero(6, N));
    const pin::ReferenceFrame world = pin::LOCAL_WORLD_ALIGNED;
    std::vector<Eigen::VectorXd> q(st.S), v(st.S), tau(st.S), a(st.S);
    for (int s = 0; s < st.S; ++s) {
        q[s] = Eigen::Map<Eigen::VectorXd>(st.theta + s * N, N);
        v[s] = Eigen::Map<Eigen::VectorXd>(st.dtheta + s * N, N);
        tau[s] = Eigen::Map<Eigen::VectorXd>(st.u + s * N, N);
        a[s] = Eigen::Map<Eigen::VectorXd>(st.ddtheta + s * N, N);
    }
    if (cfg.check) {
        const int s_ = cfg.state;
        pin::crba(model, data, q[s_]);
        Eigen::MatrixXd M = data.M;
        M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
        Eigen::MatrixXd Mr = M.transpose();  // row-major print
        bench_print("M", Mr.data(), N * N);
        Eigen::VectorXd x = pin::nonLinearEffects(model, data, q[s_], v[s_]);
        bench_print("bias", x.data(), N);
        x = pin::aba(model, data, q[s_], v[s_], tau[s_]);
        bench_print("aba", x.data(), N);
        x = pin::rnea(model, data, q[s_], v[s_], a[s_]);
        bench_print("rnea", x.data(), N);
        pin::framesForwardKinematics(model, data, q[s_]);
        pin::computeFrameJacobian(model, data, q[s_], tip, world, J);
        Eigen::Vector3d position = data.oMf[tip].translation();
        Eigen::Matrix3d Rt = data.oMf[tip].rotation().transpose();  // row-major print
        bench_print("tip_position", position.data(), 3);
        bench_print("tip_rotation", Rt.data(), 9);
        Eigen::MatrixXd Jt = J.transpose();
        bench_print("tip_jacobian", Jt.data(), 6 * N);
        x = pin::computeGeneralizedGravity(model, data, q[s_]);
        bench_print("gravity", x.data(), N);
        // the derivatives: Pinocchio fills the upper triangle of M and Minv; row-major prints
        pin::computeRNEADerivatives(model, data, q[s_], v[s_], a[s_]);
        Eigen::MatrixXd D = data.dtau_dq.transpose();
        bench_print("dtau_dq", D.data(), N * N);
        D = data.dtau_dv.transpose();
        bench_print("dtau_dv", D.data(), N * N);
        D = data.M.transpose();
        bench_print("rnea_M", D.data(), N * N);
        pin::computeABADerivatives(model, data, q[s_], v[s_], tau[s_]);
        bench_print("aba_ddq", data.ddq.data(), N);
        D = data.ddq_dq.transpose();
        bench_print("ddq_dq", D.data(), N * N);
        D = data.ddq_dv.transpose();
        bench_print("ddq_dv", D.data(), N * N);
        D = data.Minv.transpose();
        bench_print("Minv", D.data(), N * N);
        return 0;
    }
    BENCH_TIME(cfg, st, "crba+nonLinearEffects",
               (pin::crba(model, data, q[s_]), pin::nonLinearEffects(model, data, q[s_], v[s_])));
    BENCH_TIME(cfg, st, "aba", pin::aba(model, data, q[s_], v[s_], tau[s_]));
    BENCH_TIME(cfg, st, "rnea", pin::rnea(model, data, q[s_], v[s_], a[s_]));
    BENCH_TIME(cfg, st, "framesForwardKinematics+computeFrameJacobian",
               (pin::framesForwardKinematics(model, data, q[s_]),
                pin::computeFrameJacobian(model, data, q[s_], tip, world, J)));
    BENCH_TIME(cfg, st, "computeGeneralizedGravity", pin::computeGeneralizedGravity(model, data, q[s_]));
    BENCH_TIME(cfg, st, "computeRNEADerivatives", pin::computeRNEADerivatives(model, data, q[s_], v[s_], a[s_]));
    BENCH_TIME(cfg, st, "computeABADerivatives", pin::computeABADerivatives(model, data, q[s_], v[s_], tau[s_]));
    return 0;
}
