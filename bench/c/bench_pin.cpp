// The same 3-link revolute-prismatic arm in Pinocchio (as generator/pin_reference.py):
// crba + nonLinearEffects, and aba; ns per call, best of 7 runs.
#include <chrono>
#include <cstdio>

#include <pinocchio/multibody.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/algorithm/aba.hpp>

int main()
{
    namespace pin = pinocchio;
    pin::Model model;
    pin::JointIndex parent = 0;
    const int n = 3;
    const double L = 1.0, mu = 2.0, J = 0.0008;
    for (int i = 0; i < n; ++i) {
        parent = model.addJoint(parent, pin::JointModelRZ(), pin::SE3::Identity(), "R" + std::to_string(i));
        model.appendBodyToJoint(parent, pin::Inertia::Zero(), pin::SE3::Identity());
        parent = model.addJoint(parent, pin::JointModelPX(), pin::SE3::Identity(), "P" + std::to_string(i));
        const double m = mu * L;
        Eigen::Matrix3d Ic = Eigen::Matrix3d::Identity() * (J * L);
        Ic(1, 1) += m * L * L / 12;
        Ic(2, 2) += m * L * L / 12;
        model.appendBodyToJoint(parent, pin::Inertia(m, Eigen::Vector3d(-L / 2, 0, 0), Ic),
                                pin::SE3::Identity());
    }
    model.gravity.linear(Eigen::Vector3d(0, -10, 0));
    pin::Data data(model);
    Eigen::VectorXd q(6), v(6), tau(6);
    q << 0.1, 0.4, 0.2, 0.25, 1.5707963, 0.25;   // pinocchio order: q1 l1 q2 l2 q3 l3
    v << 0.5, 0.1, -0.3, -0.2, 0.8, 0.3;
    tau.setOnes();
    const long reps = 1000000;
    double best_mr = 1e9, best_fd = 1e9, sink = 0;
    for (int run = 0; run < 7; ++run) {
        auto t0 = std::chrono::steady_clock::now();
        for (long k = 0; k < reps; ++k) {
            q[0] += 1e-9;
            pin::crba(model, data, q);
            pin::nonLinearEffects(model, data, q, v);
            sink += data.M(1, 1) + data.nle[3];
        }
        auto t1 = std::chrono::steady_clock::now();
        best_mr = std::min(best_mr, std::chrono::duration<double>(t1 - t0).count());
        t0 = std::chrono::steady_clock::now();
        for (long k = 0; k < reps; ++k) {
            q[0] += 1e-9;
            pin::aba(model, data, q, v, tau);
            sink += data.ddq[2];
        }
        t1 = std::chrono::steady_clock::now();
        best_fd = std::min(best_fd, std::chrono::duration<double>(t1 - t0).count());
    }
    std::printf("crba+nonLinearEffects %.1f ns\naba %.1f ns\n", 1e9 * best_mr / reps, 1e9 * best_fd / reps);
    return sink == 12345.0;
}
