// Pinocchio's timings on the same URDF as humotion-model's benchmark (the human arm), for the
// side-by-side table in BENCHMARKS.md. Built and run by run.sh against the `pin` wheel's
// headers and libraries; not part of CI. Each figure: the median over 15 rounds of the mean
// time of 200 000 calls, with the same kinematics included as humotion's "from q" benches.
#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/jacobian.hpp>
#include <pinocchio/algorithm/frames.hpp>
#include <pinocchio/algorithm/kinematics.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/parsers/urdf.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

template <class F> double median_ns(F &&f) {
    std::vector<double> rounds;
    const int calls = 200000;
    for (int r = 0; r < 15; r++) {
        auto start = std::chrono::steady_clock::now();
        for (int i = 0; i < calls; i++) f();
        auto end = std::chrono::steady_clock::now();
        rounds.push_back(std::chrono::duration<double, std::nano>(end - start).count() / calls);
    }
    std::sort(rounds.begin(), rounds.end());
    return rounds[rounds.size() / 2];
}

int main(int argc, char **argv) {
    if (argc < 3) {
        std::fprintf(stderr, "usage: compare URDF TIP_FRAME\n");
        return 2;
    }
    pinocchio::Model model;
    pinocchio::urdf::buildModel(argv[1], model);
    pinocchio::Data data(model);
    const auto tip = model.getFrameId(argv[2]);
    // The posture and velocities of humotion's benchmark (framework/model/benches/dynamics.rs).
    Eigen::VectorXd q(model.nq), v(model.nv), a(model.nv), tau(model.nv);
    const double q0[] = {0.3, 0.2, 0.1, 1.2, 0.3, 0.1, -0.1};
    const double v0[] = {0.5, -0.4, 0.3, 0.8, -0.2, 0.4, 0.1};
    const double a0[] = {1.0, 0.5, -0.5, 2.0, 0.3, -0.4, 0.2};
    for (int i = 0; i < model.nq; i++) {
        q[i] = q0[i % 7];
        v[i] = v0[i % 7];
        a[i] = a0[i % 7];
    }
    tau.setConstant(1.0);
    Eigen::Matrix<double, 6, Eigen::Dynamic> jacobian(6, model.nv);
    volatile double sink = 0;
    std::printf("pinocchio %s, %d joints\n", PINOCCHIO_VERSION, model.nv);
    std::printf("forward kinematics + velocities: %.1f ns\n", median_ns([&] {
                    pinocchio::forwardKinematics(model, data, q, v);
                    sink = data.oMi[model.njoints - 1].translation()[0];
                }));
    std::printf("RNEA (from q, v, a): %.1f ns\n", median_ns([&] {
                    pinocchio::rnea(model, data, q, v, a);
                    sink = data.tau[0];
                }));
    std::printf("CRBA (from q, upper triangle): %.1f ns\n", median_ns([&] {
                    pinocchio::crba(model, data, q);
                    sink = data.M(0, 0);
                }));
    std::printf("CRBA (from q, full symmetric matrix): %.1f ns\n", median_ns([&] {
                    pinocchio::crba(model, data, q);
                    data.M.triangularView<Eigen::StrictlyLower>() = data.M.transpose().triangularView<Eigen::StrictlyLower>();
                    sink = data.M(1, 0);
                }));
    std::printf("hand Jacobian (from q): %.1f ns\n", median_ns([&] {
                    jacobian.setZero();
                    pinocchio::computeFrameJacobian(model, data, q, tip, pinocchio::LOCAL_WORLD_ALIGNED, jacobian);
                    sink = jacobian(0, 0);
                }));
    std::printf("forward dynamics, ABA (from q, v, tau): %.1f ns\n", median_ns([&] {
                    pinocchio::aba(model, data, q, v, tau);
                    sink = data.ddq[0];
                }));
    (void)sink;
    return 0;
}
