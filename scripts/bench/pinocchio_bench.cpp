// Pinocchio's C++ dynamics on the same robot, for `scripts/bench_dynamics.sh`: ns per call
// (median of repeats over 64 random states) of aba, rnea, crba and nonLinearEffects, with
// a free-flyer root and no gravity, printed as JSON.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <vector>

#include <pinocchio/algorithm/aba.hpp>
#include <pinocchio/algorithm/crba.hpp>
#include <pinocchio/algorithm/joint-configuration.hpp>
#include <pinocchio/algorithm/rnea.hpp>
#include <pinocchio/multibody.hpp>
#include <fstream>
#include <sstream>
#include <string>

using namespace pinocchio;

template <class F> double median_ns(int repeats, int n_states, F f) {
  const int inner = 20000 / n_states;
  for (int s = 0; s < n_states; ++s) f(s);
  std::vector<double> v;
  for (int r = 0; r < repeats; ++r) {
    auto t0 = std::chrono::steady_clock::now();
    for (int i = 0; i < inner; ++i)
      for (int s = 0; s < n_states; ++s) f(s);
    auto t1 = std::chrono::steady_clock::now();
    v.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / (inner * n_states));
  }
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

// Rebuilds the model dumped by pinocchio_model.py.
static bool load_model(const char* path, Model& model) {
  std::ifstream in(path);
  std::string line;
  while (std::getline(in, line)) {
    std::istringstream ss(line);
    std::string name, type;
    int parent;
    double r[9], p[3], ax[3], m, c[3], I[6];
    ss >> name >> type >> parent;
    for (double& x : r) ss >> x;
    for (double& x : p) ss >> x;
    for (double& x : ax) ss >> x;
    ss >> m;
    for (double& x : c) ss >> x;
    for (double& x : I) ss >> x;
    Eigen::Matrix3d R;
    R << r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8];
    SE3 placement(R, Eigen::Vector3d(p[0], p[1], p[2]));
    Eigen::Vector3d axis(ax[0], ax[1], ax[2]);
    JointIndex id;
    if (type == "FreeFlyer") id = model.addJoint(parent, JointModelFreeFlyer(), placement, name);
    else if (type == "RX") id = model.addJoint(parent, JointModelRX(), placement, name);
    else if (type == "RY") id = model.addJoint(parent, JointModelRY(), placement, name);
    else if (type == "RZ") id = model.addJoint(parent, JointModelRZ(), placement, name);
    else if (type == "RUBX") id = model.addJoint(parent, JointModelRUBX(), placement, name);
    else if (type == "RUBY") id = model.addJoint(parent, JointModelRUBY(), placement, name);
    else if (type == "RUBZ") id = model.addJoint(parent, JointModelRUBZ(), placement, name);
    else if (type == "PX") id = model.addJoint(parent, JointModelPX(), placement, name);
    else if (type == "PY") id = model.addJoint(parent, JointModelPY(), placement, name);
    else if (type == "PZ") id = model.addJoint(parent, JointModelPZ(), placement, name);
    else if (type == "RevoluteUnaligned") id = model.addJoint(parent, JointModelRevoluteUnaligned(axis), placement, name);
    else if (type == "RevoluteUnboundedUnaligned") id = model.addJoint(parent, JointModelRevoluteUnboundedUnaligned(axis), placement, name);
    else if (type == "PrismaticUnaligned") id = model.addJoint(parent, JointModelPrismaticUnaligned(axis), placement, name);
    else {
      std::fprintf(stderr, "unsupported joint type %s\n", type.c_str());
      return false;
    }
    Eigen::Matrix3d In;
    In << I[0], I[1], I[2], I[1], I[3], I[4], I[2], I[4], I[5];
    model.appendBodyToJoint(id, Inertia(m, Eigen::Vector3d(c[0], c[1], c[2]), In), SE3::Identity());
  }
  return model.njoints > 1;
}

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: pinocchio_bench MODEL.txt [REPEATS]\n");
    return 2;
  }
  const int repeats = argc > 2 ? std::atoi(argv[2]) : 15;
  Model model;
  if (!load_model(argv[1], model)) return 1;
  model.gravity.setZero();
  Data data(model);
  const int n = 64;
  Eigen::VectorXd lo = -Eigen::VectorXd::Ones(model.nq), hi = Eigen::VectorXd::Ones(model.nq);
  std::vector<Eigen::VectorXd> q, v, tau, a;
  std::srand(42);
  for (int i = 0; i < n; ++i) {
    q.push_back(randomConfiguration(model, lo, hi));
    v.push_back(Eigen::VectorXd::Random(model.nv));
    tau.push_back(Eigen::VectorXd::Random(model.nv) * 50.0);
    a.push_back(Eigen::VectorXd::Random(model.nv) * 2.0);
  }
  double sink = 0;
  double fd = median_ns(repeats, n, [&](int s) { sink += aba(model, data, q[s], v[s], tau[s])[0]; });
  double id = median_ns(repeats, n, [&](int s) { sink += rnea(model, data, q[s], v[s], a[s])[0]; });
  double h = median_ns(repeats, n, [&](int s) { sink += crba(model, data, q[s])(0, 0); });
  double cu = median_ns(repeats, n, [&](int s) { sink += nonLinearEffects(model, data, q[s], v[s])[0]; });
  std::printf("{\"nv\": %d, \"fd_ns\": %.1f, \"id_ns\": %.1f, \"h_ns\": %.1f, \"cu_ns\": %.1f, \"sink\": %g}\n",
              (int)model.nv, fd, id, h, cu, sink);
  return 0;
}
