#include "model/mesh.h"

#include <Eigen/Dense>
#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <queue>
#include <random>

#include "error.h"

namespace auface::model {

Adjacency edge_adjacency(const std::vector<uint32_t>& tris, const std::vector<float>& p, int64_t V) {
  Adjacency a;
  a.nbr.resize(static_cast<size_t>(V));
  auto add = [&](uint32_t i, uint32_t j) {
    auto& n = a.nbr[i];
    if (std::any_of(n.begin(), n.end(), [&](auto& e) { return e.first == j; })) return;
    const float dx = p[3 * i] - p[3 * j], dy = p[3 * i + 1] - p[3 * j + 1], dz = p[3 * i + 2] - p[3 * j + 2];
    n.emplace_back(j, std::sqrt(dx * dx + dy * dy + dz * dz));
  };
  for (size_t t = 0; t + 2 < tris.size(); t += 3)
    for (int e = 0; e < 3; ++e) {
      const uint32_t i = tris[t + e], j = tris[t + (e + 1) % 3];
      add(i, j);
      add(j, i);
    }
  return a;
}

std::vector<float> surface_distance(const Adjacency& adj, const std::vector<uint32_t>& sources) {
  std::vector<float> d(adj.nbr.size(), std::numeric_limits<float>::infinity());
  using Item = std::pair<float, uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<>> q;
  for (uint32_t s : sources) {
    d[s] = 0;
    q.emplace(0.0f, s);
  }
  while (!q.empty()) {
    auto [dist, v] = q.top();
    q.pop();
    if (dist > d[v]) continue;
    for (auto [w, len] : adj.nbr[v])
      if (dist + len < d[w]) {
        d[w] = dist + len;
        q.emplace(d[w], w);
      }
  }
  return d;
}

std::vector<double> vertex_normals(const std::vector<uint32_t>& tris, const std::vector<float>& p, int64_t V) {
  std::vector<double> n(static_cast<size_t>(V) * 3, 0.0);
  for (size_t t = 0; t + 2 < tris.size(); t += 3) {
    const uint32_t a = tris[t], b = tris[t + 1], c = tris[t + 2];
    double e1[3], e2[3];
    for (int k = 0; k < 3; ++k) {
      e1[k] = double(p[3 * b + k]) - p[3 * a + k];
      e2[k] = double(p[3 * c + k]) - p[3 * a + k];
    }
    const double cr[3] = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0]};
    for (uint32_t v : {a, b, c})
      for (int k = 0; k < 3; ++k) n[3 * v + k] += cr[k];  // |cross| = 2 area: area weighting
  }
  for (int64_t v = 0; v < V; ++v) {
    const double len = std::sqrt(n[3 * v] * n[3 * v] + n[3 * v + 1] * n[3 * v + 1] + n[3 * v + 2] * n[3 * v + 2]);
    if (len > 0)
      for (int k = 0; k < 3; ++k) n[3 * v + k] /= len;
  }
  return n;
}

Eigenbasis laplacian_eigenbasis(const std::vector<uint32_t>& tris, const std::vector<float>& p, int64_t V, int count) {
  using Sparse = Eigen::SparseMatrix<double>;
  const int n = static_cast<int>(V);
  if (count <= 0) return {};
  if (count > n) throw Error("laplacian_eigenbasis: asked for more eigenvectors than vertices");
  std::vector<Eigen::Triplet<double>> lt;
  Eigen::VectorXd mass = Eigen::VectorXd::Zero(n);
  for (size_t t = 0; t + 2 < tris.size(); t += 3) {
    const uint32_t idx[3] = {tris[t], tris[t + 1], tris[t + 2]};
    Eigen::Vector3d x[3];
    for (int k = 0; k < 3; ++k) x[k] = Eigen::Vector3d(p[3 * idx[k]], p[3 * idx[k] + 1], p[3 * idx[k] + 2]);
    const double area = 0.5 * (x[1] - x[0]).cross(x[2] - x[0]).norm();
    if (!(area > 1e-20)) continue;  // degenerate triangle: contributes nothing
    for (int k = 0; k < 3; ++k) {
      mass[idx[k]] += area / 3.0;
      // Cotangent of the angle at corner k weighs the opposite edge (i, j).
      const int i = (k + 1) % 3, j = (k + 2) % 3;
      const Eigen::Vector3d u = x[i] - x[k], v = x[j] - x[k];
      const double cot = u.dot(v) / std::max(u.cross(v).norm(), 1e-20);
      const double w = 0.5 * cot;
      lt.emplace_back(idx[i], idx[j], -w);
      lt.emplace_back(idx[j], idx[i], -w);
      lt.emplace_back(idx[i], idx[i], w);
      lt.emplace_back(idx[j], idx[j], w);
    }
  }
  for (int i = 0; i < n; ++i)
    if (mass[i] <= 0) mass[i] = 1e-12;  // isolated vertex
  Sparse L(n, n);
  L.setFromTriplets(lt.begin(), lt.end());
  Sparse Mm(n, n);
  {
    std::vector<Eigen::Triplet<double>> mt;
    for (int i = 0; i < n; ++i) mt.emplace_back(i, i, mass[i]);
    Mm.setFromTriplets(mt.begin(), mt.end());
  }
  // Shift-invert subspace iteration: (L + s M)^-1 M amplifies the small eigenvalues.
  const double shift = 1e-6 * L.diagonal().mean() / mass.mean() + 1e-12;
  Sparse A = L + shift * Mm;
  Eigen::SimplicialLDLT<Sparse> solver(A);
  if (solver.info() != Eigen::Success) throw Error("laplacian_eigenbasis: factorisation failed (degenerate mesh?)");
  const int q = std::min(n, count + 8);
  std::mt19937 rng(12345);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::MatrixXd X(n, q);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < q; ++j) X(i, j) = g(rng);
  Eigen::VectorXd lambda = Eigen::VectorXd::Zero(q), previous;
  for (int it = 0; it < 200; ++it) {
    Eigen::MatrixXd Y = solver.solve(Mm * X);
    const Eigen::MatrixXd Ly = Y.transpose() * (L * Y), My = Y.transpose() * (Mm * Y);
    Eigen::GeneralizedSelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (Ly + Ly.transpose()),
                                                                 0.5 * (My + My.transpose()));
    X = Y * es.eigenvectors();  // ascending eigenvalues, M-orthonormal
    previous = lambda;
    lambda = es.eigenvalues();
    if (it > 2) {
      double change = 0;
      for (int k = 0; k < count; ++k)
        change = std::max(change, std::abs(lambda[k] - previous[k]) / (std::abs(lambda[k]) + 1e-9));
      if (change < 1e-10) break;
    }
  }
  Eigenbasis out;
  for (int k = 0; k < count; ++k) {
    out.values.push_back(std::max(0.0, lambda[k]));
    // Sign convention: the largest-magnitude entry is positive (deterministic output).
    Eigen::Index imax;
    X.col(k).cwiseAbs().maxCoeff(&imax);
    const double sign = X(imax, k) < 0 ? -1.0 : 1.0;
    for (int i = 0; i < n; ++i) out.vectors.push_back(sign * X(i, k));
  }
  return out;
}

}  // namespace auface::model
