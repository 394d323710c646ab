#include "linkage/linkage.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <type_traits>

#include "common/error.h"
#include "common/units.h"

namespace primer::linkage {
namespace {

constexpr double kTwoPi = 2.0 * kPi;
// Newton stops once the loop residual is at round-off for the linkage's size.
constexpr double kNewtonTargetRelative = 1e-15;
// |sin(transmission angle)| below this is a dead point: M is singular.
constexpr double kDeadPointSine = 1e-12;

inline Vector2d Perp(const Vector2d& v) { return Vector2d(-v.y(), v.x()); }
inline double Cross(const Vector2d& a, const Vector2d& b) { return a.x() * b.y() - a.y() * b.x(); }
inline Matrix2d Rot(double t) {
  const double c = std::cos(t), s = std::sin(t);
  Matrix2d r;
  r << c, -s, s, c;
  return r;
}
// perp(R v) = P R v with P the rotation by +90 degrees.
inline Matrix2d PerpOf(const Matrix2d& r) {
  Matrix2d out;
  out.row(0) = -r.row(1);
  out.row(1) = r.row(0);
  return out;
}
// The angle equal to `angle` modulo 2π that lies within π of `near`.
inline double Unwrap(double angle, double near) {
  const double d = angle - near;
  if (d >= -kPi && d <= kPi) return angle;
  return near + std::remainder(d, kTwoPi);
}

// The angle of the direction (c, s) (any positive scale) that lies within π of `near`, i.e.
// Unwrap(atan2(s, c), near) up to a few ulp, without atan2 when the direction is close to
// `near`, as from one solve to the next: (c, s) is turned back by the table angle
// α_k = k π/32 nearest `near`, and the small rest is atan(t) = t - t³/3 + ... (|t| <= 1/8, 11
// terms: the remainder is below 1e-19 of t). The result depends on `near` only through the
// choice of k, not through its value: no drift from one solve to the next.
constexpr int kSectors = 64;  // per turn
constexpr double kSectorAngle = kTwoPi / kSectors;
struct SectorTable {
  double c[kSectors], s[kSectors];
  SectorTable() {
    for (int k = 0; k < kSectors; ++k) {
      c[k] = std::cos(k * kSectorAngle);
      s[k] = std::sin(k * kSectorAngle);
    }
  }
};
const SectorTable kSectorTable;
[[gnu::always_inline]] inline double AngleNear(double c, double s, double near) {
  const double x = near * (1.0 / kSectorAngle);
  if (std::abs(x) < 1e9) {
    const long long k = static_cast<long long>(x + (x >= 0.0 ? 0.5 : -0.5));
    const int i = static_cast<int>(k & (kSectors - 1));
    const double ck = kSectorTable.c[i], sk = kSectorTable.s[i];
    const double cr = c * ck + s * sk, sr = s * ck - c * sk;
    if (cr > 0.0 && std::abs(sr) <= 0.125 * cr) {
      // atan(t) = t - t z p(z), p(z) = 1/3 - z/5 + z²/7 - ... - z⁹/21, by Estrin's scheme
      // (four dependent multiply-adds, not ten: the solve is latency-bound).
      const double t = sr / cr, z = t * t;
      const double z2 = z * z, z4 = z2 * z2, z8 = z4 * z4;
      const double a0 = 1.0 / 3.0 - z * (1.0 / 5.0), a1 = 1.0 / 7.0 - z * (1.0 / 9.0);
      const double a2 = 1.0 / 11.0 - z * (1.0 / 13.0), a3 = 1.0 / 15.0 - z * (1.0 / 17.0);
      const double a4 = 1.0 / 19.0 - z * (1.0 / 21.0);
      const double p = (a0 + z2 * a1) + z4 * (a2 + z2 * a3) + z8 * a4;
      return static_cast<double>(k) * kSectorAngle + (t - t * z * p);
    }
  }
  return Unwrap(std::atan2(s, c), near);
}

// Row kernels over the parameter columns. Rows are padded to a multiple of 2 columns (the pad
// stays zero), so these loops run in whole vectors of two (Col2) without remainder; at np ~ 24
// the per-expression overhead of dynamic-size Eigen rows would dominate.
constexpr int kColumnBlock = 2;
inline int PaddedColumns(int n) { return (n + kColumnBlock - 1) / kColumnBlock * kColumnBlock; }
// Two columns of a row as one vector (GCC/Clang vector extension: one SSE2 register on
// x86-64), loaded and stored unaligned. The row kernels below are written in it: the
// auto-vectorizer leaves their multi-row loops scalar.
typedef double Col2 __attribute__((vector_size(2 * sizeof(double))));
inline Col2 Load2(const double* p) {
  Col2 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
inline void Store2(double* p, Col2 v) { std::memcpy(p, &v, sizeof v); }
static_assert(kColumnBlock * sizeof(double) == sizeof(Col2), "one Col2 per column block");

// A dyad's known-point differences, its four rows in one pass: (px, py, vx, vy) =
// k2 - k1 row by row, k1 and k2 the (δK x, δK y, δK̇ x, δK̇ y) rows of its known points.
inline void KnownDifference(double* const* out, const double* const* k1, const double* const* k2,
                            int n) {
  for (int c = 0; c < n; c += kColumnBlock) {
    for (int r = 0; r < 4; ++r) Store2(out[r] + c, Load2(k2[r] + c) - Load2(k1[r] + c));
  }
}
// A dyad's angle and rate rows, register-blocked in one pass over the columns:
// (δθA, δθB) = m (px, py); then the rate right-hand side (vx, vy) + u δθA + v δθB and
// (δθ̇A, δθ̇B) = m of it: rhs = (px, py, vx, vy), out = (δθA, δθB, δθ̇A, δθ̇B). With kCopy, the
// four rows are written to `copy` (the output rows) as well.
template <bool kCopy>
inline void SolveDyadRows(double* const* out, const double* const* rhs, const Matrix2d& m,
                          const Vector2d& u, const Vector2d& v, double* const* copy, int n) {
  const double m00 = m(0, 0), m01 = m(0, 1), m10 = m(1, 0), m11 = m(1, 1);
  const double ux = u.x(), uy = u.y(), wx = v.x(), wy = v.y();
  for (int c = 0; c < n; c += kColumnBlock) {
    const Col2 x = Load2(rhs[0] + c), y = Load2(rhs[1] + c);
    const Col2 a = m00 * x + m01 * y, b = m10 * x + m11 * y;
    const Col2 rx = Load2(rhs[2] + c) + ux * a + wx * b;
    const Col2 ry = Load2(rhs[3] + c) + uy * a + wy * b;
    const Col2 ra = m00 * rx + m01 * ry, rb = m10 * rx + m11 * ry;
    Store2(out[0] + c, a);
    Store2(out[1] + c, b);
    Store2(out[2] + c, ra);
    Store2(out[3] + c, rb);
    if constexpr (kCopy) {
      Store2(copy[0] + c, a);
      Store2(copy[1] + c, b);
      Store2(copy[2] + c, ra);
      Store2(copy[3] + c, rb);
    }
  }
}
// The four rows of a point Q = K + q on a body with angle rows (dth, dw) and rate w, from the
// rows k of its known point K (q = R (q - k) in world axes), in one pass:
// δQ = δK + perp(q) δθ, δQ̇ = δK̇ + perp(q) δθ̇ - w q δθ (the local terms are added after).
inline void PointRows(double* const* out, const double* const* k, const Vector2d& q, double w,
                      const double* dth, const double* dw, int n) {
  const double px = -q.y(), py = q.x(), cx = -w * q.x(), cy = -w * q.y();
  for (int c = 0; c < n; c += kColumnBlock) {
    const Col2 t = Load2(dth + c), r = Load2(dw + c);
    const Col2 o0 = Load2(k[0] + c) + px * t;
    const Col2 o1 = Load2(k[1] + c) + py * t;
    const Col2 o2 = Load2(k[2] + c) + px * r + cx * t;
    const Col2 o3 = Load2(k[3] + c) + py * r + cy * t;
    Store2(out[0] + c, o0);
    Store2(out[1] + c, o1);
    Store2(out[2] + c, o2);
    Store2(out[3] + c, o3);
  }
}

}  // namespace

bool LinkageOptions::IsValid(std::string* why) const {
  auto fail = [why](const std::string& message) {
    if (why) *why = message;
    return false;
  };
  if (!(residual_tolerance_m > 0.0 && std::isfinite(residual_tolerance_m))) {
    return fail(::primer::internal::Concatenate("LinkageOptions: residual_tolerance_m = ",
                                      residual_tolerance_m, ", must be > 0"));
  }
  if (max_newton_iterations < 1) {
    return fail(::primer::internal::Concatenate("LinkageOptions: max_newton_iterations = ",
                                      max_newton_iterations, ", must be >= 1"));
  }
  if (!(singularity_warning_deg > 0.0 && singularity_warning_deg < 90.0)) {
    return fail(::primer::internal::Concatenate("LinkageOptions: singularity_warning_deg = ",
                                      singularity_warning_deg, ", must be in (0, 90)"));
  }
  return true;
}

// ---------------------------------------------------------------------------------------------
// Construction: topology, plan, assembly modes.

Linkage::Linkage(Mechanism mechanism, const LinkageOptions& options)
    : mechanism_(std::move(mechanism)), options_(options) {
  std::string why;
  PRIMER_THROW_UNLESS(options_.IsValid(&why), why);
  nominal_parameters_ = mechanism_.ParameterValues();
  for (const LinkDefinition& link : mechanism_.links) angle_names_.push_back(link.angle_name);
  for (const RelativeAngle& r : mechanism_.relative_angles) angle_names_.push_back(r.name);

  point_offset_.push_back(0);
  for (const PointDefinition& p : mechanism_.ground) points_.push_back(&p);
  for (const LinkDefinition& link : mechanism_.links) {
    point_offset_.push_back(static_cast<int>(points_.size()));
    for (const PointDefinition& p : link.points) points_.push_back(&p);
  }
  BuildPlan();
  needs_origin_.assign(num_links() + 1, 0);
  dyad_of_body_.assign(num_links() + 1, -1);
  side_of_body_.assign(num_links() + 1, -1);
  needs_origin_[crank_.body] = 1;
  for (std::size_t d = 0; d < dyads_.size(); ++d) {
    DyadStep& dy = dyads_[d];
    // Known points on earlier dyads' bodies are exported by those dyads (dyads are solved in
    // order, so the body's dyad is an earlier one).
    for (int side = 0; side < 2; ++side) {
      const BodyPoint& k = side == 0 ? dy.k1 : dy.k2;
      const int owner = dyad_of_body_[k.body];
      if (owner < 0) continue;
      int slot = -1;
      for (std::size_t e = 0; e < exports_.size(); ++e) {
        if (exports_[e].point == k.point) slot = static_cast<int>(e);
      }
      if (slot < 0) {
        const int owner_side = side_of_body_[k.body];
        const DyadStep& o = dyads_[owner];
        exports_.push_back(ExportSlot{owner, owner_side, k.point, owner_side == 0 ? o.a1 : o.b2});
        slot = static_cast<int>(exports_.size()) - 1;
      }
      dy.k_slot[side] = slot;
    }
    dyad_of_body_[dy.body_a] = dyad_of_body_[dy.body_b] = static_cast<int>(d);
    side_of_body_[dy.body_a] = 0;
    side_of_body_[dy.body_b] = 1;
  }
  for (const NewtonStep& step : newton_) {
    for (int b : step.bodies) needs_origin_[b] = 1;
    for (const NewtonJoint& jt : step.joints) {
      needs_origin_[jt.a.body] = needs_origin_[jt.b.body] = 1;
    }
  }
  needs_origin_[0] = 0;  // the ground's rows are zero and never written

  // Solve the reference configuration with the mechanism's own values, choosing branches.
  reference_angles_.assign(num_links() + 1, 0.0);
  for (int i = 0; i < num_links(); ++i) {
    reference_angles_[i + 1] = mechanism_.links[i].initial_angle.value_or(0.0);
  }
  LinkageWorkspace ws(*this);
  const Termination status = SolveImpl(*this, this, nominal_parameters_,
                                       mechanism_.reference_crank_angle, 0.0, 0.0, false, &ws);
  PRIMER_THROW_UNLESS(status == Termination::kConverged, mechanism_.file, ": mechanism '",
                      mechanism_.name, "' does not assemble at its reference crank angle: ",
                      ws.failure());
  for (int b = 1; b <= num_links(); ++b) reference_angles_[b] = ws.th_[b];
}

int Linkage::GlobalPoint(const PointReference& ref) const {
  return point_offset_[ref.body] + ref.point;
}

void Linkage::BuildPlan() {
  const Mechanism& m = mechanism_;
  const std::string where = m.file.empty() ? std::string("mechanism") : m.file;
  const int n = num_links();
  const int j = static_cast<int>(m.joints.size());
  PRIMER_THROW_UNLESS(3 * n - 2 * j == 1, where, ": mechanism '", m.name, "' has ", n,
                      " moving links and ", j, " revolute joints: 3*", n, " - 2*", j, " = ",
                      3 * n - 2 * j, " degrees of freedom, expected 1 (the crank)");
  PRIMER_THROW_UNLESS(m.input_link >= 0 && m.input_link < n, where, ": no input link");

  std::vector<bool> known(n + 1, false), used(j, false);
  known[0] = true;
  const int crank_body = m.input_link + 1;
  int crank_joint = -1;
  for (int e = 0; e < j; ++e) {
    const JointDefinition& jd = m.joints[e];
    if ((jd.a.body == 0 && jd.b.body == crank_body) || (jd.b.body == 0 && jd.a.body == crank_body)) {
      PRIMER_THROW_UNLESS(crank_joint < 0, where, ": the input link '", m.links[m.input_link].name,
                          "' is pinned to the ground more than once; a crank has one pivot");
      crank_joint = e;
    }
  }
  PRIMER_THROW_UNLESS(crank_joint >= 0, where, ": the input link '", m.links[m.input_link].name,
                      "' is not pinned to the ground");
  {
    const JointDefinition& jd = m.joints[crank_joint];
    const PointReference g = jd.a.body == 0 ? jd.a : jd.b;
    const PointReference c = jd.a.body == 0 ? jd.b : jd.a;
    crank_ = CrankStep{crank_body, BodyPoint{0, GlobalPoint(g)}, GlobalPoint(c)};
    used[crank_joint] = true;
    known[crank_body] = true;
    groups_.push_back(SolveGroup{SolveGroup::Kind::kCrank, "crank " + m.links[m.input_link].name,
                                 {m.input_link}, {crank_joint}});
  }

  // The other end of joint e, seen from body `body` (or nullptr if e does not touch it).
  auto other_end = [&](int e, int body, PointReference* mine, PointReference* other) {
    const JointDefinition& jd = m.joints[e];
    if (jd.a.body == body) {
      *mine = jd.a;
      *other = jd.b;
      return true;
    }
    if (jd.b.body == body) {
      *mine = jd.b;
      *other = jd.a;
      return true;
    }
    return false;
  };

  // Greedy dyad decomposition: any two unknown links pinned together, each also pinned to a
  // known body, form an RRR dyad that closes in closed form.
  bool progress = !options_.force_newton;
  while (progress) {
    progress = false;
    for (int e = 0; e < j && !progress; ++e) {
      if (used[e]) continue;
      const JointDefinition& jab = m.joints[e];
      if (known[jab.a.body] || known[jab.b.body]) continue;
      for (int flip = 0; flip < 2 && !progress; ++flip) {
        const PointReference pa = flip ? jab.b : jab.a;
        const PointReference pb = flip ? jab.a : jab.b;
        int ea = -1, eb = -1;
        PointReference a_mine, a_other, b_mine, b_other;
        for (int f = 0; f < j && ea < 0; ++f) {
          if (used[f] || f == e) continue;
          PointReference mine, other;
          if (other_end(f, pa.body, &mine, &other) && known[other.body]) {
            ea = f;
            a_mine = mine;
            a_other = other;
          }
        }
        for (int f = 0; f < j && eb < 0; ++f) {
          if (used[f] || f == e || f == ea) continue;
          PointReference mine, other;
          if (other_end(f, pb.body, &mine, &other) && known[other.body]) {
            eb = f;
            b_mine = mine;
            b_other = other;
          }
        }
        if (ea < 0 || eb < 0) continue;
        DyadStep d;
        d.group = static_cast<int>(groups_.size());
        d.body_a = pa.body;
        d.body_b = pb.body;
        d.k1 = BodyPoint{a_other.body, GlobalPoint(a_other)};
        d.k2 = BodyPoint{b_other.body, GlobalPoint(b_other)};
        d.a1 = GlobalPoint(a_mine);
        d.a_j = GlobalPoint(pa);
        d.b_j = GlobalPoint(pb);
        d.b2 = GlobalPoint(b_mine);
        groups_.push_back(SolveGroup{
            SolveGroup::Kind::kDyad,
            "dyad " + m.BodyName(pa.body) + "-" + m.BodyName(pb.body) + " (joint " +
                m.PointName(pa) + " = " + m.PointName(pb) + ")",
            {pa.body - 1, pb.body - 1},
            {ea, e, eb}});
        used[e] = used[ea] = used[eb] = true;
        known[pa.body] = known[pb.body] = true;
        step_order_.push_back(static_cast<int>(dyads_.size()));
        dyads_.push_back(d);
        progress = true;
      }
    }
  }

  // Whatever remains is one Newton group on the full loop equations.
  NewtonStep step;
  step.unknown_of_body.assign(n + 1, -1);
  SolveGroup group{SolveGroup::Kind::kNewton, "", {}, {}};
  for (int b = 1; b <= n; ++b) {
    if (known[b]) continue;
    step.unknown_of_body[b] = static_cast<int>(step.bodies.size());
    step.bodies.push_back(b);
    group.links.push_back(b - 1);
  }
  if (!step.bodies.empty()) {
    for (int e = 0; e < j; ++e) {
      if (used[e]) continue;
      const JointDefinition& jd = m.joints[e];
      PRIMER_THROW_UNLESS(!(known[jd.a.body] && known[jd.b.body]), where, ":",
                          jd.where.line > 0 ? std::to_string(jd.where.line) + ":" : "",
                          " joint [", m.PointName(jd.a), ", ", m.PointName(jd.b),
                          "] joins two bodies already fixed by the other joints: the mechanism "
                          "is over-constrained there and under-constrained elsewhere");
      step.joints.push_back(NewtonJoint{BodyPoint{jd.a.body, GlobalPoint(jd.a)},
                                        BodyPoint{jd.b.body, GlobalPoint(jd.b)}});
      group.joints.push_back(e);
      used[e] = true;
    }
    std::string names;
    for (int b : step.bodies) {
      names += (names.empty() ? "" : ", ") + m.BodyName(b);
      PRIMER_THROW_UNLESS(m.links[b - 1].initial_angle.has_value(), where, ": link '",
                          m.BodyName(b),
                          "' is in a loop that does not decompose into dyads and is solved by "
                          "Newton: give its initial_deg (its angle at the reference crank angle)");
    }
    PRIMER_THROW_UNLESS(2 * step.joints.size() == 3 * step.bodies.size(), where,
                        ": links {", names, "} have ", step.bodies.size(), " unknown poses but ",
                        step.joints.size(), " joints: not one degree of freedom overall");
    group.name = "newton group {" + names + "}";
    step.group = static_cast<int>(groups_.size());
    step.reference_q = VectorX::Zero(3 * static_cast<int>(step.bodies.size()));
    groups_.push_back(group);
    step_order_.push_back(-static_cast<int>(newton_.size()) - 1);
    newton_.push_back(std::move(step));
  }
}

int Linkage::AngleIndex(std::string_view name) const {
  for (int i = 0; i < num_angles(); ++i) {
    if (angle_names_[i] == name) return i;
  }
  for (int i = 0; i < num_links(); ++i) {
    if (mechanism_.links[i].name == name) return i;
  }
  std::string known;
  for (const std::string& a : angle_names_) known += (known.empty() ? "" : ", ") + a;
  PRIMER_THROW("mechanism '", mechanism_.name, "' has no angle '", name, "' (it has: ", known,
               ")");
}

int Linkage::ParameterIndex(std::string_view name) const {
  const int index = mechanism_.ParameterIndex(name);
  if (index >= 0) return index;
  std::string known;
  for (const Parameter& p : mechanism_.parameters) known += (known.empty() ? "" : ", ") + p.name;
  PRIMER_THROW("mechanism '", mechanism_.name, "' has no parameter '", name, "' (it has: ",
               known, ")");
}

// ---------------------------------------------------------------------------------------------
// Workspace.

LinkageWorkspace::LinkageWorkspace(const Linkage& linkage)
    : linkage_(&linkage), np_(linkage.num_parameters()) {
  const int nb = linkage.num_links() + 1;
  const int npoints = static_cast<int>(linkage.points_.size());
  evaluated_at_ = VectorX::Zero(np_);
  local_.assign(npoints, Vector2d::Zero());
  for (const PointDefinition* p : linkage.points_) {
    gradient_offset_x_.push_back(static_cast<int>(gradient_x_.size()));
    gradient_x_.resize(gradient_x_.size() + p->x.dependencies().size(), 0.0);
    gradient_offset_y_.push_back(static_cast<int>(gradient_y_.size()));
    gradient_y_.resize(gradient_y_.size() + p->y.dependencies().size(), 0.0);
  }
  o_.assign(nb, Vector2d::Zero());
  od_.assign(nb, Vector2d::Zero());
  odd_.assign(nb, Vector2d::Zero());
  th_.assign(nb, 0.0);
  if (!linkage.reference_angles_.empty()) th_ = linkage.reference_angles_;
  r_.assign(nb, Matrix2d::Identity());
  thd_.assign(nb, 0.0);
  thdd_.assign(nb, 0.0);
  for (const Linkage::NewtonStep& step : linkage.newton_) {
    const int nq = static_cast<int>(step.reference_q.size());
    const int ne = 2 * static_cast<int>(step.joints.size());
    q_.push_back(step.reference_q);
    jacobian_.push_back(MatrixX::Zero(ne, nq));
    lu_.emplace_back(nq);
    residual_.push_back(VectorX::Zero(ne));
    qd_.push_back(VectorX::Zero(nq));
    qdd_.push_back(VectorX::Zero(nq));
  }
  const int na = linkage.num_angles();
  out_angle_ = VectorX::Zero(na);
  out_rate_ = VectorX::Zero(na);
  out_acceleration_ = VectorX::Zero(na);
  out_d_angle_ = RowMajorMatrixX::Zero(na, np_);
  out_d_rate_ = RowMajorMatrixX::Zero(na, np_);
  out_curvature_ = VectorX::Zero(na);
  out_curvature_rate_ = VectorX::Zero(na);
  out_d_angle_along_ = RowMajorMatrixX::Zero(na, np_);
  out_d_rate_along_ = RowMajorMatrixX::Zero(na, np_);
  out_d_curvature_ = RowMajorMatrixX::Zero(na, np_);
  probe_p_ = VectorX::Zero(np_);
  taylor_.assign(8 * (linkage.num_links() + 1) + 2 * npoints, internal::TaylorJet{});
  taylor_values_.assign(taylor_.size(), internal::TaylorJetN<0>{});
  for (const Linkage::NewtonStep& step : linkage.newton_) {
    const int nq = static_cast<int>(step.reference_q.size());
    taylor_rhs_.push_back(MatrixX::Zero(nq, 3 + 3 * internal::kTaylorBlock));
    taylor_sol_.push_back(MatrixX::Zero(nq, 3 + 3 * internal::kTaylorBlock));
  }
  transmission_sine_.assign(linkage.dyads_.size(), -1.0);
  dyad_length_.assign(2 * linkage.dyads_.size(), 0.0);
  // Per parameter the point coordinates (2 i + axis) whose expressions read it.
  reader_begin_.assign(np_ + 1, 0);
  for (const PointDefinition* def : linkage.points_) {
    for (int k : def->x.dependencies()) ++reader_begin_[k + 1];
    for (int k : def->y.dependencies()) ++reader_begin_[k + 1];
  }
  for (int k = 0; k < np_; ++k) reader_begin_[k + 1] += reader_begin_[k];
  readers_.assign(reader_begin_[np_], 0);
  {
    std::vector<int> next(reader_begin_.begin(), reader_begin_.end() - 1);
    for (int i = 0; i < npoints; ++i) {
      for (int k : linkage.points_[i]->x.dependencies()) readers_[next[k]++] = 2 * i;
      for (int k : linkage.points_[i]->y.dependencies()) readers_[next[k]++] = 2 * i + 1;
    }
  }
  coordinate_dirty_.assign(2 * npoints, 0);
  dirty_coordinates_.assign(2 * npoints, 0);
  out_crank_partial_ = VectorX::Zero(na);
  failure_.reserve(256);
  std::vector<int> all(np_);
  for (int i = 0; i < np_; ++i) all[i] = i;
  SetDerivativeParameters(all);
}

void LinkageWorkspace::SetDerivativeParameters(const std::vector<int>& parameters) {
  const Linkage& L = *linkage_;
  column_of_parameter_.assign(np_, -1);
  parameter_of_column_.clear();
  for (int p : parameters) {
    PRIMER_THROW_UNLESS(p >= 0 && p < np_, "LinkageWorkspace::SetDerivativeParameters: index ",
                        p, " is not a parameter of mechanism '", L.mechanism_.name, "' (0..",
                        np_ - 1, ")");
    PRIMER_THROW_UNLESS(column_of_parameter_[p] < 0,
                        "LinkageWorkspace::SetDerivativeParameters: parameter '",
                        L.mechanism_.parameters[p].name, "' is listed twice");
    column_of_parameter_[p] = static_cast<int>(parameter_of_column_.size());
    parameter_of_column_.push_back(p);
  }
  nact_ = static_cast<int>(parameter_of_column_.size());
  ncols_ = PaddedColumns(std::max(nact_, 1));
  all_active_ = nact_ == np_;
  for (int c = 0; c < nact_ && all_active_; ++c) all_active_ = parameter_of_column_[c] == c;
  // The column of each point coordinate's dependency (-1: not differentiated).
  columns_x_.clear();
  columns_y_.clear();
  for (const PointDefinition* def : L.points_) {
    for (int dep : def->x.dependencies()) columns_x_.push_back(column_of_parameter_[dep]);
    for (int dep : def->y.dependencies()) columns_y_.push_back(column_of_parameter_[dep]);
  }
  const int nb = L.num_links() + 1;
  // How far each point's gradient reaches into the columns, and from it the width of every
  // body's derivative rows (zero beyond) and of every dyad's kernels.
  {
    const int npoints = static_cast<int>(L.points_.size());
    std::vector<int> reach(npoints, 0);
    for (int i = 0; i < npoints; ++i) {
      const PointDefinition& def = *L.points_[i];
      for (std::size_t k = 0; k < def.x.dependencies().size(); ++k) {
        reach[i] = std::max(reach[i], columns_x_[gradient_offset_x_[i] + k] + 1);
      }
      for (std::size_t k = 0; k < def.y.dependencies().size(); ++k) {
        reach[i] = std::max(reach[i], columns_y_[gradient_offset_y_[i] + k] + 1);
      }
    }
    body_width_.assign(nb, 0);
    dyad_width_.assign(L.dyads_.size(), 0);
    body_width_[L.crank_.body] = PaddedColumns(
        std::max(reach[L.crank_.ground_point.point], reach[L.crank_.crank_point]));
    for (int step_id : L.step_order_) {
      if (step_id >= 0) {
        const Linkage::DyadStep& d = L.dyads_[step_id];
        int w = std::max(body_width_[d.k1.body], body_width_[d.k2.body]);
        for (int pt : {d.k1.point, d.k2.point, d.a1, d.a_j, d.b_j, d.b2}) w = std::max(w, reach[pt]);
        // The points it exports too: their rows are rewritten over this width at every solve
        // (a column beyond it would accumulate).
        for (const Linkage::ExportSlot& e : L.exports_) {
          if (e.dyad == step_id) w = std::max({w, reach[e.point], reach[e.anchor]});
        }
        w = std::min(PaddedColumns(w), ncols_);
        dyad_width_[step_id] = w;
        body_width_[d.body_a] = body_width_[d.body_b] = w;
      } else {
        for (int b : L.newton_[-step_id - 1].bodies) body_width_[b] = ncols_;
      }
    }
  }
  evaluated_ = false;  // the gradient entries are refilled for the new columns at the next Solve
  export_rows_ = RowMajorMatrixX::Zero(4 * static_cast<int>(L.exports_.size()), ncols_);
  ground_rows_ = RowMajorMatrixX::Zero(4 * static_cast<int>(L.mechanism_.ground.size()), ncols_);
  BuildGradStructure();
  d_th_ = RowMajorMatrixX::Zero(nb, ncols_);
  d_thd_ = RowMajorMatrixX::Zero(nb, ncols_);
  d_o_ = RowMajorMatrixX::Zero(2 * nb, ncols_);
  d_od_ = RowMajorMatrixX::Zero(2 * nb, ncols_);
  scratch_ = RowMajorMatrixX::Zero(12, ncols_);
  rhs_p_.clear();
  dq_.clear();
  dqd_.clear();
  for (const Linkage::NewtonStep& step : L.newton_) {
    const int nq = static_cast<int>(step.reference_q.size());
    const int ne = 2 * static_cast<int>(step.joints.size());
    rhs_p_.push_back(MatrixX::Zero(ne, nact_));
    dq_.push_back(MatrixX::Zero(nq, nact_));
    dqd_.push_back(MatrixX::Zero(nq, nact_));
  }
  out_d_angle_.setZero();
  out_d_rate_.setZero();
  out_d_angle_along_.setZero();
  out_d_rate_along_.setZero();
  out_d_curvature_.setZero();
  solved_derivatives_ = false;  // the derivative rows were resized
  // Which point coordinates are affine in the differentiated parameters: their gradient in
  // those columns must not move when those parameters move (probed at two points about the
  // nominal values; a coordinate's expression is smooth, so a non-affine one cannot match).
  affine_x_.clear();
  affine_y_.clear();
  const VectorX& p0 = L.nominal_parameters_;
  double g0[Expression::kMaxDependencies], g1[Expression::kMaxDependencies];
  std::size_t offset_x = 0, offset_y = 0;
  auto affine = [&](const Expression& e, const int* columns) {
    bool any = false;
    for (std::size_t k = 0; k < e.dependencies().size(); ++k) any = any || columns[k] >= 0;
    if (!any) return true;
    e.Evaluate(p0, g0);
    for (double f : {0.05, -0.08}) {
      VectorX p = p0;
      for (std::size_t k = 0; k < e.dependencies().size(); ++k) {
        if (columns[k] < 0) continue;
        const int i = e.dependencies()[k];
        p[i] += f * std::max(std::abs(p0[i]), 1e-3) * (1.0 + 0.31 * static_cast<double>(k));
      }
      e.Evaluate(p, g1);
      for (std::size_t k = 0; k < e.dependencies().size(); ++k) {
        if (columns[k] < 0) continue;
        const double size = std::max(std::abs(g0[k]), std::abs(g1[k]));
        if (!(std::abs(g1[k] - g0[k]) <= 1e-13 * size)) return false;
      }
    }
    return true;
  };
  differentiated_x_.clear();
  differentiated_y_.clear();
  for (const PointDefinition* def : L.points_) {
    auto differentiated = [&](const Expression& e, const int* columns) {
      for (std::size_t k = 0; k < e.dependencies().size(); ++k) {
        if (columns[k] >= 0) return char{1};
      }
      return char{0};
    };
    differentiated_x_.push_back(differentiated(def->x, columns_x_.data() + offset_x));
    differentiated_y_.push_back(differentiated(def->y, columns_y_.data() + offset_y));
    affine_x_.push_back(affine(def->x, columns_x_.data() + offset_x) ? 1 : 0);
    affine_y_.push_back(affine(def->y, columns_y_.data() + offset_y) ? 1 : 0);
    offset_x += def->x.dependencies().size();
    offset_y += def->y.dependencies().size();
  }
  moving_coordinates_.clear();
  for (std::size_t i = 0; i < differentiated_x_.size(); ++i) {
    if (differentiated_x_[i]) moving_coordinates_.push_back(2 * static_cast<int>(i));
    if (differentiated_y_[i]) moving_coordinates_.push_back(2 * static_cast<int>(i) + 1);
  }
  local_rate_.assign(L.points_.size(), Vector2d::Zero());
  local_acceleration_.assign(L.points_.size(), Vector2d::Zero());
}

void LinkageWorkspace::BuildGradStructure() {
  const Linkage& L = *linkage_;
  grad_entries_.clear();
  grad_begin_.clear();
  grad_terms_.clear();
  grad_term_begin_.clear();
  // The list being built: its columns and, per column, the gradient entries it sums.
  std::vector<int> cols;
  std::vector<std::vector<GradTerm>> terms;
  auto add = [&](int c, GradTerm t) {
    std::size_t pos = std::find(cols.begin(), cols.end(), c) - cols.begin();
    if (pos == cols.size()) {
      cols.push_back(c);
      terms.emplace_back();
    }
    terms[pos].push_back(t);
  };
  auto accumulate = [&](int i, double sign) {
    const PointDefinition& def = *L.points_[i];
    for (std::size_t k = 0; k < def.x.dependencies().size(); ++k) {
      const int src = gradient_offset_x_[i] + static_cast<int>(k);
      if (columns_x_[src] >= 0) add(columns_x_[src], GradTerm{src, 0, sign});
    }
    for (std::size_t k = 0; k < def.y.dependencies().size(); ++k) {
      const int src = gradient_offset_y_[i] + static_cast<int>(k);
      if (columns_y_[src] >= 0) add(columns_y_[src], GradTerm{src, 1, sign});
    }
  };
  auto emit = [&] {
    grad_begin_.push_back(static_cast<int>(grad_entries_.size()));
    for (std::size_t pos = 0; pos < cols.size(); ++pos) {
      grad_entries_.push_back(GradEntry{cols[pos], 0.0, 0.0});
      grad_term_begin_.push_back(static_cast<int>(grad_terms_.size()));
      grad_terms_.insert(grad_terms_.end(), terms[pos].begin(), terms[pos].end());
    }
    cols.clear();
    terms.clear();
  };
  for (std::size_t i = 0; i < L.points_.size(); ++i) {
    accumulate(static_cast<int>(i), 1.0);
    emit();
  }
  for (const Linkage::DyadStep& d : L.dyads_) {
    accumulate(d.a_j, 1.0);
    accumulate(d.a1, -1.0);
    emit();
    accumulate(d.b_j, 1.0);
    accumulate(d.b2, -1.0);
    emit();
  }
  for (const Linkage::ExportSlot& e : L.exports_) {
    accumulate(e.point, 1.0);
    accumulate(e.anchor, -1.0);
    emit();
  }
  grad_begin_.push_back(static_cast<int>(grad_entries_.size()));
  grad_term_begin_.push_back(static_cast<int>(grad_terms_.size()));
}

void LinkageWorkspace::FillGradEntries() {
  for (std::size_t e = 0; e < grad_entries_.size(); ++e) {
    double gx = 0.0, gy = 0.0;
    for (int k = grad_term_begin_[e]; k < grad_term_begin_[e + 1]; ++k) {
      const GradTerm& t = grad_terms_[k];
      if (t.y) {
        gy += t.sign * gradient_y_[t.src];
      } else {
        gx += t.sign * gradient_x_[t.src];
      }
    }
    grad_entries_[e].gx = gx;
    grad_entries_[e].gy = gy;
  }
  // Ground points (global ids 0..): position rows = their gradient (one entry per column;
  // the other columns stay 0), velocity rows 0.
  const int nground = static_cast<int>(linkage_->mechanism_.ground.size());
  for (int g = 0; g < nground; ++g) {
    for (int k = grad_begin_[g]; k < grad_begin_[g + 1]; ++k) {
      ground_rows_(4 * g, grad_entries_[k].col) = grad_entries_[k].gx;
      ground_rows_(4 * g + 1, grad_entries_[k].col) = grad_entries_[k].gy;
    }
  }
}

Linkage::BodyPoint LinkageWorkspace::Find(std::string_view body, std::string_view point) const {
  const Mechanism& m = linkage_->mechanism();
  int b = -1;
  const std::vector<PointDefinition>* points = nullptr;
  if (body == "ground") {
    b = 0;
    points = &m.ground;
  } else {
    for (int i = 0; i < linkage_->num_links(); ++i) {
      if (m.links[i].name == body) {
        b = i + 1;
        points = &m.links[i].points;
      }
    }
  }
  PRIMER_THROW_UNLESS(b >= 0, "mechanism '", m.name, "' has no link '", body, "'");
  for (std::size_t i = 0; i < points->size(); ++i) {
    if ((*points)[i].name == point) {
      return Linkage::BodyPoint{b, linkage_->point_offset_[b] + static_cast<int>(i)};
    }
  }
  PRIMER_THROW("mechanism '", m.name, "': '", body, "' has no point '", point, "'");
}

Vector2d LinkageWorkspace::PointPosition(std::string_view body, std::string_view point) const {
  const Linkage::BodyPoint bp = Find(body, point);
  return o_[bp.body] + Rot(th_[bp.body]) * local_[bp.point];
}

double LinkageWorkspace::transmission_deg(int d) const {
  const double sine = transmission_sine_[d];
  if (sine < 0.0) return -1.0;
  return RadiansToDegrees(std::asin(std::min(1.0, sine)));
}

Vector2d LinkageWorkspace::unit(int i) const {
  const int nl = linkage_->num_links();
  if (i < nl) return Vector2d(r_[i + 1](0, 0), r_[i + 1](1, 0));
  const RelativeAngle& rel = linkage_->mechanism_.relative_angles[i - nl];
  const Matrix2d& a = r_[rel.plus_link + 1];
  const Matrix2d& b = r_[rel.minus_link + 1];
  // cos(a - b) = ca cb + sa sb, sin(a - b) = sa cb - ca sb.
  return Vector2d(a(0, 0) * b(0, 0) + a(1, 0) * b(1, 0), a(1, 0) * b(0, 0) - a(0, 0) * b(1, 0));
}

Vector2d LinkageWorkspace::PointVelocity(std::string_view body, std::string_view point) const {
  const Linkage::BodyPoint bp = Find(body, point);
  return od_[bp.body] + thd_[bp.body] * Perp(Rot(th_[bp.body]) * local_[bp.point]);
}

// ---------------------------------------------------------------------------------------------
// The solver.

namespace {

// Everything the solver does to one workspace, as small inline kernels.
struct Kernels {
  const Linkage& linkage;
  LinkageWorkspace& ws;
};

}  // namespace

Termination Solve(const Linkage& linkage, const Eigen::Ref<const VectorX>& p,
                  double crank_angle, double crank_rate, double crank_acceleration,
                  bool with_derivatives, LinkageWorkspace* workspace) {
  return Linkage::SolveImpl(linkage, nullptr, p, crank_angle, crank_rate, crank_acceleration,
                            with_derivatives, workspace);
}

Termination internal::SolveInto(const Linkage& linkage, const Eigen::Ref<const VectorX>& p,
                                double crank_angle, double crank_rate,
                                double crank_acceleration, bool with_derivatives,
                                LinkageWorkspace* workspace, double* d_angle_rows,
                                double* d_rate_rows) {
  PRIMER_DEMAND((d_angle_rows == nullptr) == (d_rate_rows == nullptr));
  return Linkage::SolveImpl(linkage, nullptr, p, crank_angle, crank_rate, crank_acceleration,
                            with_derivatives, workspace, d_angle_rows, d_rate_rows);
}

Termination Linkage::SolveImpl(const Linkage& L, Linkage* reference,
                               const Eigen::Ref<const VectorX>& p, double crank_angle,
                               double crank_rate, double crank_acceleration,
                               bool with_derivatives, LinkageWorkspace* wsp,
                               double* d_angle_rows, double* d_rate_rows) {
  PRIMER_DEMAND(wsp != nullptr);
  LinkageWorkspace& ws = *wsp;
  PRIMER_THROW_UNLESS(p.size() == L.num_parameters(), "linkage Solve: p has size ", p.size(),
                      ", mechanism '", L.mechanism_.name, "' has ", L.num_parameters(),
                      " parameters");
  const int np = ws.ncols_;  // differentiated parameters, padded; the pad stays zero
  ws.failed_group_ = -1;
  ws.failure_.clear();
  ws.solved_ = ws.solved_derivatives_ = ws.solved_motion_ = false;

  // Local points depend on the parameters only: evaluate once per parameter vector.
  // Bitwise comparison (a -0 for a 0 only costs a re-evaluation).
  if (!ws.evaluated_ ||
      std::memcmp(p.data(), ws.evaluated_at_.data(), sizeof(double) * p.size()) != 0) {
    // Only the coordinates that read a changed parameter are evaluated again (a plant with
    // moving primers changes a few site parameters at every solve; most coordinates read none
    // of them), found through each parameter's list of readers. The others' values and
    // gradients are those of a fresh evaluation: an expression reads nothing but its
    // dependencies.
    const bool all = !ws.evaluated_;
    int num_dirty = 0;
    if (all) {
      const int num_coordinates = 2 * static_cast<int>(L.points_.size());
      for (int c = 0; c < num_coordinates; ++c) ws.dirty_coordinates_[num_dirty++] = c;
    } else {
      for (int k = 0; k < ws.np_; ++k) {
        if (std::memcmp(p.data() + k, ws.evaluated_at_.data() + k, sizeof(double)) == 0) continue;
        for (int r = ws.reader_begin_[k]; r < ws.reader_begin_[k + 1]; ++r) {
          const int c = ws.readers_[r];
          if (ws.coordinate_dirty_[c]) continue;
          ws.coordinate_dirty_[c] = 1;
          ws.dirty_coordinates_[num_dirty++] = c;
        }
      }
    }
    for (int n = 0; n < num_dirty; ++n) {
      const int c = ws.dirty_coordinates_[n];
      ws.coordinate_dirty_[c] = 0;
      const int i = c / 2;
      const PointDefinition& def = *L.points_[i];
      if (c % 2 == 0) {
        ws.local_[i].x() = def.x.Evaluate(p, ws.gradient_x_.data() + ws.gradient_offset_x_[i]);
      } else {
        ws.local_[i].y() = def.y.Evaluate(p, ws.gradient_y_.data() + ws.gradient_offset_y_[i]);
      }
    }
    ws.evaluated_at_ = p;
    ws.evaluated_ = true;
    ws.grad_entries_stale_ = true;  // filled when a solve needs derivatives
    for (std::size_t d = 0; d < L.dyads_.size(); ++d) {
      const DyadStep& dy = L.dyads_[d];
      ws.dyad_length_[2 * d] = (ws.local_[dy.a_j] - ws.local_[dy.a1]).norm();
      ws.dyad_length_[2 * d + 1] = (ws.local_[dy.b_j] - ws.local_[dy.b2]).norm();
    }
    ws.length_scale_ = 1e-3;
    for (const Vector2d& v : ws.local_) {
      ws.length_scale_ = std::max(ws.length_scale_, v.lpNorm<Eigen::Infinity>());
    }
  }

  if (with_derivatives && ws.grad_entries_stale_) {
    ws.FillGradEntries();
    ws.grad_entries_stale_ = false;
  }

  // rows (x, y) += M * d(list)/dp over the differentiated columns: `list` is a point (its
  // index) or a dyad's link vector (BuildGradStructure). x_row, y_row: double* or Eigen rows.
  auto add_local = [&](int list, const Matrix2d& M, auto&& x_row, auto&& y_row) {
    const LinkageWorkspace::GradEntry* e = ws.grad_entries_.data() + ws.grad_begin_[list];
    const LinkageWorkspace::GradEntry* end = ws.grad_entries_.data() + ws.grad_begin_[list + 1];
    const double m00 = M(0, 0), m01 = M(0, 1), m10 = M(1, 0), m11 = M(1, 1);
    for (; e != end; ++e) {
      x_row[e->col] += m00 * e->gx + m01 * e->gy;
      y_row[e->col] += m10 * e->gx + m11 * e->gy;
    }
  };
  // The position and velocity rows of a vector fixed on a body with rotation r and rate w:
  // rows[0], rows[1] += r δv and rows[2], rows[3] += w perp(r δv), δv = d(list)/dp.
  auto add_local_moving = [&](int list, const Matrix2d& r, double w, double* const* rows) {
    const LinkageWorkspace::GradEntry* e = ws.grad_entries_.data() + ws.grad_begin_[list];
    const LinkageWorkspace::GradEntry* end = ws.grad_entries_.data() + ws.grad_begin_[list + 1];
    const double r00 = r(0, 0), r01 = r(0, 1), r10 = r(1, 0), r11 = r(1, 1);
    double* __restrict px = rows[0];
    double* __restrict py = rows[1];
    double* __restrict vx = rows[2];
    double* __restrict vy = rows[3];
    for (; e != end; ++e) {
      const double x = r00 * e->gx + r01 * e->gy, y = r10 * e->gx + r11 * e->gy;
      px[e->col] += x;
      py[e->col] += y;
      vx[e->col] -= w * y;
      vy[e->col] += w * x;
    }
  };
  const int num_points = static_cast<int>(L.points_.size());
  auto link_vector_a = [&](int dyad) { return num_points + 2 * dyad; };
  auto link_vector_b = [&](int dyad) { return num_points + 2 * dyad + 1; };

  struct PointKin {
    Vector2d p, v, a, rk;
    Matrix2d r;
  };
  auto kin = [&](const BodyPoint& bp) {
    PointKin k;
    const int b = bp.body;
    k.r = ws.r_[b];
    k.rk = k.r * ws.local_[bp.point];
    const Vector2d prk = Perp(k.rk);
    k.p = ws.o_[b] + k.rk;
    k.v = ws.od_[b] + ws.thd_[b] * prk;
    k.a = ws.odd_[b] + ws.thdd_[b] * prk - ws.thd_[b] * ws.thd_[b] * k.rk;
    return k;
  };
  // Parameter derivatives of a point's position into scratch rows (row, row+1) and of its
  // velocity into (row+2, row+3).
  auto point_tangent = [&](const BodyPoint& bp, const PointKin& k, int row, int np) {
    const int b = bp.body;
    if (b == 0) {
      // A ground point moves only with its own parameters.
      for (int r = row; r < row + 4; ++r) std::fill_n(ws.scratch_.row(r).data(), np, 0.0);
      add_local(bp.point, Matrix2d::Identity(), ws.scratch_.row(row).data(),
                ws.scratch_.row(row + 1).data());
      return;
    }
    const double w = ws.thd_[b];
    double* out[4] = {ws.scratch_.row(row).data(), ws.scratch_.row(row + 1).data(),
                      ws.scratch_.row(row + 2).data(), ws.scratch_.row(row + 3).data()};
    const double* origin[4] = {ws.d_o_.row(2 * b).data(), ws.d_o_.row(2 * b + 1).data(),
                               ws.d_od_.row(2 * b).data(), ws.d_od_.row(2 * b + 1).data()};
    PointRows(out, origin, k.rk, w, ws.d_th_.row(b).data(), ws.d_thd_.row(b).data(), np);
    add_local_moving(bp.point, k.r, w, out);
  };

  // --- Crank.
  {
    const CrankStep& c = L.crank_;
    const int b = c.body;
    const Vector2d g = ws.local_[c.ground_point.point];
    ws.r_[b] = Rot(crank_angle);
    const Matrix2d& r = ws.r_[b];
    const Vector2d ra = r * ws.local_[c.crank_point];
    ws.th_[b] = crank_angle;
    ws.thd_[b] = crank_rate;
    ws.thdd_[b] = crank_acceleration;
    ws.o_[b] = g - ra;
    ws.od_[b] = -crank_rate * Perp(ra);
    ws.odd_[b] = -crank_acceleration * Perp(ra) + crank_rate * crank_rate * ra;
    if (with_derivatives) {
      // The crank's angle rows stay zero (set so with the columns; nothing else writes them).
      double* ox = ws.d_o_.row(2 * b).data();
      double* oy = ws.d_o_.row(2 * b + 1).data();
      double* vx = ws.d_od_.row(2 * b).data();
      double* vy = ws.d_od_.row(2 * b + 1).data();
      std::fill_n(ox, np, 0.0);
      std::fill_n(oy, np, 0.0);
      std::fill_n(vx, np, 0.0);
      std::fill_n(vy, np, 0.0);
      add_local(c.ground_point.point, Matrix2d::Identity(), ox, oy);
      double* const rows[4] = {ox, oy, vx, vy};
      add_local_moving(c.crank_point, -r, crank_rate, rows);
    }
  }

  const double scale = ws.length_scale_;  // for round-off targets
  // The output derivative rows: the caller's or the workspace's. When the differentiated
  // columns are all parameters in order and need no padding, the dyads write their angle and
  // rate rows there directly (no copy at the end).
  double* const out_da = d_angle_rows != nullptr ? d_angle_rows : ws.out_d_angle_.data();
  double* const out_dr = d_rate_rows != nullptr ? d_rate_rows : ws.out_d_rate_.data();
  const bool direct_rows = with_derivatives && ws.all_active_ && ws.ncols_ == ws.np_;

  auto crank_deg = [&] { return RadiansToDegrees(crank_angle); };

  for (int step_id : L.step_order_) {
    if (step_id >= 0) {
      // --- RRR dyad.
      const DyadStep& d = L.dyads_[step_id];
      const int A = d.body_a, B = d.body_b;
      const PointKin k1 = kin(d.k1), k2 = kin(d.k2);
      const Vector2d ua = ws.local_[d.a_j] - ws.local_[d.a1];
      const Vector2d ub = ws.local_[d.b_j] - ws.local_[d.b2];
      const Vector2d dk = k2.p - k1.p;
      // |uA| and |uB| depend on the parameters only (computed with the local points).
      // In squared distances: the solve's chain of dependent square roots and divisions (dyad
      // after dyad) is its latency.
      const double dist2 = dk.squaredNorm(), r1 = ws.dyad_length_[2 * step_id],
                   r2 = ws.dyad_length_[2 * step_id + 1];
      if (!(dist2 > 0.0) || dist2 > (r1 + r2) * (r1 + r2) || dist2 < (r1 - r2) * (r1 - r2) ||
          !(r1 > 0.0) || !(r2 > 0.0)) {
        const double dist = std::sqrt(dist2);
        ws.failed_group_ = d.group;
        ws.failure_ = ::primer::internal::Concatenate(
            L.groups_[d.group].name, " cannot close at crank angle ", crank_deg(),
            " deg: its known joints are ", MetresToMillimetres(dist),
            " mm apart but its links reach only [", MetresToMillimetres(std::abs(r1 - r2)), ", ",
            MetresToMillimetres(r1 + r2), "] mm");
        return Termination::kInfeasible;
      }
      // J on branch sigma: the intersection of |J - K1| = r1 and |J - K2| = r2, polished by
      // Newton on those two circle equations (no trigonometry on the hot path).
      // J = K1 + (a/d) dk ± (h/d) perp(dk), a = (r1² - r2² + d²)/(2d), h = sqrt(r1² - a²).
      const double inv_dist2 = 1.0 / dist2;
      const double a_d = 0.5 * (r1 * r1 - r2 * r2 + dist2) * inv_dist2;  // a/d
      const double h_d = std::sqrt(std::max(0.0, r1 * r1 * inv_dist2 - a_d * a_d));  // h/d
      auto joint_for = [&](double sigma) {
        Vector2d j = k1.p + a_d * dk + (sigma * h_d) * Perp(dk);
        for (int it = 0; it < 2; ++it) {
          const Vector2d e1 = j - k1.p, e2 = j - k2.p;
          const Vector2d f(e1.squaredNorm() - r1 * r1, e2.squaredNorm() - r2 * r2);
          if (f.lpNorm<Eigen::Infinity>() <= kNewtonTargetRelative * scale * scale) break;
          const double det = 2.0 * Cross(e1, e2);
          if (!(std::abs(det) > 0.0)) break;
          // [2 e1^T; 2 e2^T] dj = -f
          j.x() -= (2.0 * e2.y() * f.x() - 2.0 * e1.y() * f.y()) / det;
          j.y() -= (-2.0 * e2.x() * f.x() + 2.0 * e1.x() * f.y()) / det;
        }
        return j;
      };
      // The rotation taking local u to world w (|w| = |u| up to round-off), and its angle.
      // (`u_norm` = |u|.)
      // 1/(|u| |w|) = y²/sqrt(e) with y = 1/|u| and e = |w|² y² = 1 up to the polish's
      // residual: one Newton step for 1/sqrt from 1, y² (1.5 - 0.5 e), error (3/8)(e - 1)²,
      // at round-off for |e - 1| < 1e-8 (else the square root): no square root and no division
      // on the solve's dependent chain.
      auto set_rotation = [](const Vector2d& u, double u_norm, const Vector2d& w, Matrix2d* r) {
        const double y2 = 1.0 / (u_norm * u_norm);  // depends on the parameters only
        const double e = w.squaredNorm() * y2;
        const double inv_n =
            std::abs(e - 1.0) < 1e-8 ? y2 * (1.5 - 0.5 * e) : 1.0 / (u_norm * w.norm());
        const double c = u.dot(w) * inv_n, s = Cross(u, w) * inv_n;
        *r << c, -s, s, c;
      };
      // The same and its angle in (-π, π] (for the branch choice; the solve uses AngleNear).
      auto rotation = [&](const Vector2d& u, double u_norm, const Vector2d& w, Matrix2d* r) {
        set_rotation(u, u_norm, w, r);
        return std::atan2((*r)(1, 0), (*r)(0, 0));
      };
      double sigma = d.sigma;
      if (reference != nullptr) {
        // Pick the branch nearest the given initial angles (counter-clockwise if none).
        const auto& la = L.mechanism_.links[A - 1];
        const auto& lb = L.mechanism_.links[B - 1];
        double cost[2] = {0.0, 0.0};
        for (int s = 0; s < 2; ++s) {
          const Vector2d j = joint_for(s == 0 ? 1.0 : -1.0);
          Matrix2d r;
          const double ta = rotation(ua, r1, j - k1.p, &r), tb = rotation(ub, r2, j - k2.p, &r);
          if (la.initial_angle) cost[s] += std::pow(std::remainder(ta - *la.initial_angle, kTwoPi), 2);
          if (lb.initial_angle) cost[s] += std::pow(std::remainder(tb - *lb.initial_angle, kTwoPi), 2);
        }
        sigma = cost[1] < cost[0] ? -1.0 : 1.0;
        reference->dyads_[step_id].sigma = sigma;
      }
      const Vector2d joint = joint_for(sigma);
      Matrix2d& ra = ws.r_[A];
      Matrix2d& rb = ws.r_[B];
      set_rotation(ua, r1, joint - k1.p, &ra);
      set_rotation(ub, r2, joint - k2.p, &rb);
      const double tha = AngleNear(ra(0, 0), ra(1, 0), ws.th_[A]);
      const double thb = AngleNear(rb(0, 0), rb(1, 0), ws.th_[B]);
      const Vector2d wa = ra * ua, wb = rb * ub;
      // M = [perp(wA), -perp(wB)] and its inverse.
      const double det = wa.y() * wb.x() - wa.x() * wb.y();  // = -cross(wA, wB)
      Matrix2d minv;
      minv << -wb.x(), -wb.y(), -wa.x(), -wa.y();  // adj(M)
      minv *= 1.0 / det;
      const double sine = std::abs(det) / (r1 * r2);
      ws.transmission_sine_[step_id] = sine;
      if (!(sine > kDeadPointSine) || !std::isfinite(tha) || !std::isfinite(thb)) {
        ws.failed_group_ = d.group;
        ws.failure_ = ::primer::internal::Concatenate(
            L.groups_[d.group].name, " is at a dead point at crank angle ", crank_deg(),
            " deg (transmission angle 0): rates are unbounded");
        return Termination::kNumericalFailure;
      }
      ws.th_[A] = tha;
      ws.th_[B] = thb;
      // Rates and accelerations: M [θ̇A; θ̇B] = K̇2 - K̇1, and the same M for accelerations.
      const Vector2d rates = minv * (k2.v - k1.v);
      const double wA = rates.x(), wB = rates.y();
      const Vector2d accels = minv * (k2.a - k1.a + wA * wA * wa - wB * wB * wb);
      ws.thd_[A] = wA;
      ws.thd_[B] = wB;
      ws.thdd_[A] = accels.x();
      ws.thdd_[B] = accels.y();
      const Vector2d ra1 = ra * ws.local_[d.a1], rb2 = rb * ws.local_[d.b2];
      ws.o_[A] = k1.p - ra1;
      ws.od_[A] = k1.v - wA * Perp(ra1);
      ws.odd_[A] = k1.a - accels.x() * Perp(ra1) + wA * wA * ra1;
      ws.o_[B] = k2.p - rb2;
      ws.od_[B] = k2.v - wB * Perp(rb2);
      ws.odd_[B] = k2.a - accels.y() * Perp(rb2) + wB * wB * rb2;

      if (with_derivatives) {
        auto& S = ws.scratch_;
        // Every row of this dyad is zero beyond the columns its inputs reach.
        const int np = ws.dyad_width_[step_id];
        // δK1, δK̇1 (x, y each) and the same for K2: an earlier dyad's export slot, a ground
        // point's rows, the crank's origin rows (its angle rows are zero: the point's own
        // local terms are added below), or built from a Newton body's rows into scratch rows
        // 0-3 and 4-7.
        const double* kr[2][4];
        bool on_crank[2] = {false, false};
        for (int side = 0; side < 2; ++side) {
          const int slot = d.k_slot[side];
          const BodyPoint& k = side == 0 ? d.k1 : d.k2;
          if (slot >= 0) {
            for (int r = 0; r < 4; ++r) kr[side][r] = ws.export_rows_.row(4 * slot + r).data();
          } else if (k.body == 0) {
            // A ground point: its rows are its own gradient (no velocity), set per parameters.
            for (int r = 0; r < 4; ++r) kr[side][r] = ws.ground_rows_.row(4 * k.point + r).data();
          } else if (k.body == L.crank_.body) {
            kr[side][0] = ws.d_o_.row(2 * k.body).data();
            kr[side][1] = ws.d_o_.row(2 * k.body + 1).data();
            kr[side][2] = ws.d_od_.row(2 * k.body).data();
            kr[side][3] = ws.d_od_.row(2 * k.body + 1).data();
            on_crank[side] = true;
          } else {
            point_tangent(k, side == 0 ? k1 : k2, 4 * side, np);
            for (int r = 0; r < 4; ++r) kr[side][r] = S.row(4 * side + r).data();
          }
        }
        // M [δθA; δθB] = -(δK1 - δK2 + R_A δuA - R_B δuB)
        // M [δθ̇A; δθ̇B] = -(δK̇1 - δK̇2) + θ̇A wA δθA - θ̇B wB δθB
        //                  - θ̇A perp(R_A δuA) + θ̇B perp(R_B δuB)
        // The right-hand sides' parts without δθ first (dense known-point rows, then the
        // sparse local terms), then both solves in one pass.
        double* const rhs[4] = {S.row(8).data(), S.row(9).data(), S.row(10).data(),
                                S.row(11).data()};
        KnownDifference(rhs, kr[0], kr[1], np);
        // A known point on the crank: δK = δo + R δk, δK̇ = δȯ + θ̇ perp(R δk), its local
        // terms added with `sign` to rows built from kr[side] (K1 enters rp, rv with a minus).
        auto add_crank_terms = [&](int side, double sign, double* const* rows) {
          if (!on_crank[side]) return;
          const BodyPoint& k = side == 0 ? d.k1 : d.k2;
          add_local_moving(k.point, sign * ws.r_[k.body], ws.thd_[k.body], rows);
        };
        add_crank_terms(0, -1.0, rhs);
        add_crank_terms(1, 1.0, rhs);
        add_local_moving(link_vector_a(step_id), -ra, wA, rhs);  // -R_A δuA, uA = a_j - a1
        add_local_moving(link_vector_b(step_id), rb, wB, rhs);   // +R_B δuB, uB = b_j - b2
        double* dtha = ws.d_th_.row(A).data();
        double* dthb = ws.d_th_.row(B).data();
        double* dwa = ws.d_thd_.row(A).data();
        double* dwb = ws.d_thd_.row(B).data();
        double* const rows[4] = {dtha, dthb, dwa, dwb};
        if (direct_rows) {
          // Straight into the output rows too (links A - 1 and B - 1), zero beyond the width.
          double* const out[4] = {out_da + (A - 1) * ws.np_, out_da + (B - 1) * ws.np_,
                                  out_dr + (A - 1) * ws.np_, out_dr + (B - 1) * ws.np_};
          SolveDyadRows<true>(rows, rhs, minv, wA * wa, -wB * wb, out, np);
          for (double* row : out) std::fill(row + np, row + ws.np_, 0.0);
        } else {
          SolveDyadRows<false>(rows, rhs, minv, wA * wa, -wB * wb, nullptr, np);
        }
        // Points later dyads read: Q = K + R (q - k) on the same body, so
        // δQ = δK + perp(R (q - k)) δθ + R δ(q - k),
        // δQ̇ = δK̇ + perp(R (q - k)) δθ̇ - θ̇ R (q - k) δθ + θ̇ perp(R δ(q - k)).
        for (std::size_t e = 0; e < L.exports_.size(); ++e) {
          const ExportSlot& slot = L.exports_[e];
          if (slot.dyad != step_id) continue;
          const int side = slot.side;
          const Matrix2d& r = side == 0 ? ra : rb;
          const double w = side == 0 ? wA : wB;
          const Vector2d rq = r * (ws.local_[slot.point] - ws.local_[slot.anchor]);
          double* q[4];
          for (int i = 0; i < 4; ++i) q[i] = ws.export_rows_.row(4 * e + i).data();
          PointRows(q, kr[side], rq, w, side == 0 ? dtha : dthb, side == 0 ? dwa : dwb, np);
          add_crank_terms(side, 1.0, q);
          const int list = link_vector_a(static_cast<int>(L.dyads_.size())) + static_cast<int>(e);
          add_local_moving(list, r, w, q);
        }
        // Origins (for Newton groups that read these bodies): o = K - R k, ȯ = K̇ - θ̇ perp(R k).
        auto origin = [&](int body, int side, const Vector2d& rk, const Matrix2d& r, int point,
                          double w, const double* dth, const double* dw) {
          double* o[4] = {ws.d_o_.row(2 * body).data(), ws.d_o_.row(2 * body + 1).data(),
                          ws.d_od_.row(2 * body).data(), ws.d_od_.row(2 * body + 1).data()};
          PointRows(o, kr[side], -rk, w, dth, dw, np);
          add_crank_terms(side, 1.0, o);
          add_local_moving(point, -r, w, o);
        };
        if (L.needs_origin_[A]) origin(A, 0, ra1, ra, d.a1, wA, dtha, dwa);
        if (L.needs_origin_[B]) origin(B, 1, rb2, rb, d.b2, wB, dthb, dwb);
      }
    } else {
      // --- Newton group on the full loop equations, q = (x, y, θ) per unknown body.
      const int n = -step_id - 1;
      const NewtonStep& step = L.newton_[n];
      VectorX& q = ws.q_[n];
      MatrixX& jac = ws.jacobian_[n];
      VectorX& res = ws.residual_[n];
      auto& lu = ws.lu_[n];
      const int nb = static_cast<int>(step.bodies.size());
      auto set_poses = [&] {
        for (int i = 0; i < nb; ++i) {
          const int b = step.bodies[i];
          ws.o_[b] = q.segment<2>(3 * i);
          ws.th_[b] = q[3 * i + 2];
          ws.r_[b] = Rot(ws.th_[b]);
        }
      };
      if (reference != nullptr) {
        // Initial guess: the given angles, positions placed joint by joint from known bodies.
        std::vector<bool> placed(L.num_links() + 1, true);
        for (int b : step.bodies) {
          placed[b] = false;
          ws.th_[b] = *L.mechanism_.links[b - 1].initial_angle;
        }
        for (int pass = 0; pass < nb; ++pass) {
          for (const NewtonJoint& jt : step.joints) {
            for (int side = 0; side < 2; ++side) {
              const BodyPoint& from = side ? jt.b : jt.a;
              const BodyPoint& to = side ? jt.a : jt.b;
              if (placed[from.body] && !placed[to.body]) {
                const Vector2d p_from = ws.o_[from.body] + Rot(ws.th_[from.body]) * ws.local_[from.point];
                ws.o_[to.body] = p_from - Rot(ws.th_[to.body]) * ws.local_[to.point];
                placed[to.body] = true;
              }
            }
          }
        }
        for (int i = 0; i < nb; ++i) {
          const int b = step.bodies[i];
          q.segment<2>(3 * i) = ws.o_[b];
          q[3 * i + 2] = ws.th_[b];
        }
      }
      bool converged = false;
      double res_norm = std::numeric_limits<double>::infinity();
      for (int it = 0; it <= L.options_.max_newton_iterations; ++it) {
        set_poses();
        jac.setZero();
        for (std::size_t e = 0; e < step.joints.size(); ++e) {
          const NewtonJoint& jt = step.joints[e];
          const PointKin ka = kin(jt.a), kb = kin(jt.b);
          res.segment<2>(2 * e) = ka.p - kb.p;
          const int ia = step.unknown_of_body[jt.a.body];
          const int ib = step.unknown_of_body[jt.b.body];
          if (ia >= 0) {
            jac.block<2, 2>(2 * e, 3 * ia) += Matrix2d::Identity();
            jac.block<2, 1>(2 * e, 3 * ia + 2) += Perp(ka.rk);
          }
          if (ib >= 0) {
            jac.block<2, 2>(2 * e, 3 * ib) -= Matrix2d::Identity();
            jac.block<2, 1>(2 * e, 3 * ib + 2) -= Perp(kb.rk);
          }
        }
        res_norm = res.lpNorm<Eigen::Infinity>();
        if (!std::isfinite(res_norm)) break;
        if (res_norm <= kNewtonTargetRelative * scale) {
          converged = true;
          break;
        }
        if (it == L.options_.max_newton_iterations) break;
        lu.compute(jac);
        q.noalias() -= lu.solve(res);
      }
      if (!converged && res_norm <= L.options_.residual_tolerance_m) converged = true;
      if (!converged) {
        ws.failed_group_ = step.group;
        ws.failure_ = ::primer::internal::Concatenate(L.groups_[step.group].name,
                                            " did not close at crank angle ", crank_deg(),
                                            " deg: loop residual ", res_norm, " m after ",
                                            L.options_.max_newton_iterations,
                                            " Newton iterations");
        return Termination::kInfeasible;
      }
      lu.compute(jac);
      if (!(std::abs(lu.determinant()) > 0.0)) {
        ws.failed_group_ = step.group;
        ws.failure_ = ::primer::internal::Concatenate(L.groups_[step.group].name,
                                            " is singular at crank angle ", crank_deg(), " deg");
        return Termination::kNumericalFailure;
      }
      if (reference != nullptr) reference->newton_[n].reference_q = q;
      // Velocities: Φ_q q̇ = -(known bodies' point velocities); accelerations likewise with the
      // centripetal terms of the unknown bodies.
      VectorX& qd = ws.qd_[n];
      VectorX& qdd = ws.qdd_[n];
      for (std::size_t e = 0; e < step.joints.size(); ++e) {
        const NewtonJoint& jt = step.joints[e];
        Vector2d c = Vector2d::Zero();
        const int ia = step.unknown_of_body[jt.a.body];
        const int ib = step.unknown_of_body[jt.b.body];
        if (ia < 0) c += kin(jt.a).v;
        if (ib < 0) c -= kin(jt.b).v;
        res.segment<2>(2 * e) = -c;
      }
      qd = lu.solve(res);
      for (int i = 0; i < nb; ++i) {
        ws.od_[step.bodies[i]] = qd.segment<2>(3 * i);
        ws.thd_[step.bodies[i]] = qd[3 * i + 2];
      }
      for (std::size_t e = 0; e < step.joints.size(); ++e) {
        const NewtonJoint& jt = step.joints[e];
        const int ia = step.unknown_of_body[jt.a.body];
        const int ib = step.unknown_of_body[jt.b.body];
        const PointKin ka = kin(jt.a), kb = kin(jt.b);
        Vector2d c = Vector2d::Zero();
        c += ia < 0 ? ka.a : Vector2d(-ws.thd_[jt.a.body] * ws.thd_[jt.a.body] * ka.rk);
        c -= ib < 0 ? kb.a : Vector2d(-ws.thd_[jt.b.body] * ws.thd_[jt.b.body] * kb.rk);
        res.segment<2>(2 * e) = -c;
      }
      qdd = lu.solve(res);
      for (int i = 0; i < nb; ++i) {
        ws.odd_[step.bodies[i]] = qdd.segment<2>(3 * i);
        ws.thdd_[step.bodies[i]] = qdd[3 * i + 2];
      }
      if (with_derivatives) {
        MatrixX& rhs = ws.rhs_p_[n];
        // Positions: Φ_q δq = -(δP_a - δP_b) over the parts not in δq.
        auto side_terms = [&](const BodyPoint& bp, double sign, int e, bool velocity) {
          const PointKin k = kin(bp);
          const int i = step.unknown_of_body[bp.body];
          auto& S = ws.scratch_;
          if (i < 0) {
            point_tangent(bp, k, 0, np);
            const int r = velocity ? 2 : 0;
            rhs.row(2 * e) += sign * S.row(r).head(ws.nact_);
            rhs.row(2 * e + 1) += sign * S.row(r + 1).head(ws.nact_);
          } else if (!velocity) {
            S.row(0).setZero();
            S.row(1).setZero();
            add_local(bp.point, sign * k.r, S.row(0), S.row(1));
            rhs.row(2 * e) += S.row(0).head(ws.nact_);
            rhs.row(2 * e + 1) += S.row(1).head(ws.nact_);
          } else {
            // θ̇ (-R s δθ + perp(R δs))
            const double w = ws.thd_[bp.body];
            S.row(0) = (-sign * w * k.rk.x()) * ws.d_th_.row(bp.body);
            S.row(1) = (-sign * w * k.rk.y()) * ws.d_th_.row(bp.body);
            add_local(bp.point, sign * w * PerpOf(k.r), S.row(0), S.row(1));
            rhs.row(2 * e) += S.row(0).head(ws.nact_);
            rhs.row(2 * e + 1) += S.row(1).head(ws.nact_);
          }
        };
        for (int pass = 0; pass < 2; ++pass) {
          const bool velocity = pass == 1;
          rhs.setZero();
          for (std::size_t e = 0; e < step.joints.size(); ++e) {
            side_terms(step.joints[e].a, 1.0, static_cast<int>(e), velocity);
            side_terms(step.joints[e].b, -1.0, static_cast<int>(e), velocity);
          }
          MatrixX& out = velocity ? ws.dqd_[n] : ws.dq_[n];
          out.noalias() = -lu.solve(rhs);
          for (int i = 0; i < nb; ++i) {
            const int b = step.bodies[i];
            if (velocity) {
              ws.d_od_.row(2 * b).head(ws.nact_) = out.row(3 * i);
              ws.d_od_.row(2 * b + 1).head(ws.nact_) = out.row(3 * i + 1);
              ws.d_thd_.row(b).head(ws.nact_) = out.row(3 * i + 2);
            } else {
              ws.d_o_.row(2 * b).head(ws.nact_) = out.row(3 * i);
              ws.d_o_.row(2 * b + 1).head(ws.nact_) = out.row(3 * i + 1);
              ws.d_th_.row(b).head(ws.nact_) = out.row(3 * i + 2);
            }
          }
        }
      }
    }
  }

  // Every solution is checked by the loop-closure residual of every joint.
  double residual = 0.0;  // squared until the end: one square root, not one per joint
  for (const JointDefinition& jd : L.mechanism_.joints) {
    const int pa = L.GlobalPoint(jd.a), pb = L.GlobalPoint(jd.b);
    const Vector2d gap = (ws.o_[jd.a.body] + ws.r_[jd.a.body] * ws.local_[pa]) -
                         (ws.o_[jd.b.body] + ws.r_[jd.b.body] * ws.local_[pb]);
    residual = std::max(residual, gap.squaredNorm());
  }
  residual = std::sqrt(residual);
  ws.residual_m_ = residual;
  if (!(residual <= L.options_.residual_tolerance_m)) {
    ws.failed_group_ = -1;
    ws.failure_ = ::primer::internal::Concatenate("loop-closure residual ", residual,
                                        " m exceeds the tolerance ",
                                        L.options_.residual_tolerance_m, " m at crank angle ",
                                        crank_deg(), " deg");
    return Termination::kNumericalFailure;
  }

  // Outputs: link angles, then relative angles; derivative rows into the caller's rows or the
  // workspace's.
  const int nl = L.num_links();
  const int full = ws.np_;
  // The workspace's own rows are zero outside the differentiated columns (set so with the
  // columns, never written there): only those columns need writing. A caller's rows get all.
  const bool sparse = d_angle_rows == nullptr && !ws.all_active_;
  const int* column_parameter = ws.parameter_of_column_.data();
  for (int i = 0; i < nl; ++i) {
    ws.out_angle_[i] = ws.th_[i + 1];
    ws.out_rate_[i] = ws.thd_[i + 1];
    ws.out_acceleration_[i] = ws.thdd_[i + 1];
    if (with_derivatives && sparse) {
      const double* dth = ws.d_th_.row(i + 1).data();
      const double* dthd = ws.d_thd_.row(i + 1).data();
      double* a = out_da + i * full;
      double* r = out_dr + i * full;
      for (int c = 0; c < ws.nact_; ++c) {
        a[column_parameter[c]] = dth[c];
        r[column_parameter[c]] = dthd[c];
      }
    } else if (with_derivatives && !(direct_rows && L.dyad_of_body_[i + 1] >= 0)) {
      ws.ScatterColumns(ws.d_th_.row(i + 1).data(), out_da + i * full);
      ws.ScatterColumns(ws.d_thd_.row(i + 1).data(), out_dr + i * full);
    }
  }
  for (std::size_t r = 0; r < L.mechanism_.relative_angles.size(); ++r) {
    const RelativeAngle& rel = L.mechanism_.relative_angles[r];
    const int i = nl + static_cast<int>(r);
    ws.out_angle_[i] = ws.out_angle_[rel.plus_link] - ws.out_angle_[rel.minus_link];
    ws.out_rate_[i] = ws.out_rate_[rel.plus_link] - ws.out_rate_[rel.minus_link];
    ws.out_acceleration_[i] =
        ws.out_acceleration_[rel.plus_link] - ws.out_acceleration_[rel.minus_link];
    if (with_derivatives) {
      // Distinct rows of the same arrays: they do not overlap.
      const double* __restrict ap = out_da + rel.plus_link * full;
      const double* __restrict am = out_da + rel.minus_link * full;
      const double* __restrict rp = out_dr + rel.plus_link * full;
      const double* __restrict rm = out_dr + rel.minus_link * full;
      double* __restrict a = out_da + i * full;
      double* __restrict r = out_dr + i * full;
      if (sparse) {
        for (int c = 0; c < ws.nact_; ++c) {
          const int k = column_parameter[c];
          a[k] = ap[k] - am[k];
          r[k] = rp[k] - rm[k];
        }
      } else {
        for (int k = 0; k < full; ++k) {
          a[k] = ap[k] - am[k];
          r[k] = rp[k] - rm[k];
        }
      }
    }
  }
  (void)np;
  ws.solved_ = true;
  ws.solved_derivatives_ = with_derivatives;
  return Termination::kConverged;
}

void LinkageWorkspace::PointPositionDerivative(std::string_view body, std::string_view point,
                                               Matrix2X* derivative) const {
  PRIMER_DEMAND(derivative != nullptr);
  const Linkage::BodyPoint bp = Find(body, point);
  const int b = bp.body;
  // In the differentiated columns first.
  Eigen::Matrix<double, 2, Eigen::Dynamic> d_origin(2, ncols_);
  OriginDerivative(b, &d_origin);
  const Vector2d prk = Perp(r_[b] * local_[bp.point]);
  Eigen::Matrix<double, 2, Eigen::Dynamic> compact(2, ncols_);
  compact.row(0) = d_origin.row(0) + prk.x() * d_th_.row(b);
  compact.row(1) = d_origin.row(1) + prk.y() * d_th_.row(b);
  AddLocalDerivative(bp.point, r_[b], &compact);
  derivative->setZero(2, np_);
  for (int c = 0; c < nact_; ++c) derivative->col(parameter_of_column_[c]) = compact.col(c);
}

void LinkageWorkspace::OriginDerivative(int b,
                                        Eigen::Matrix<double, 2, Eigen::Dynamic>* d) const {
  const Linkage& L = *linkage_;
  // Kept by the solver (ground, crank, Newton bodies and the bodies Newton groups read), else
  // rebuilt from the dyad that placed the body, o = K - R k (K its known joint on its parent,
  // whose origin is rebuilt the same way).
  if (b == 0 || L.needs_origin_[b] || L.dyad_of_body_[b] < 0) {
    d->row(0) = d_o_.row(2 * b);
    d->row(1) = d_o_.row(2 * b + 1);
    return;
  }
  const Linkage::DyadStep& dy = L.dyads_[L.dyad_of_body_[b]];
  const bool side_a = L.side_of_body_[b] == 0;
  const Linkage::BodyPoint known = side_a ? dy.k1 : dy.k2;
  const int anchor = side_a ? dy.a1 : dy.b2;
  const int parent = known.body;
  OriginDerivative(parent, d);
  const Vector2d rk_parent = r_[parent] * local_[known.point];
  d->row(0) += -rk_parent.y() * d_th_.row(parent);
  d->row(1) += rk_parent.x() * d_th_.row(parent);
  AddLocalDerivative(known.point, r_[parent], d);
  const Vector2d rk = r_[b] * local_[anchor];
  d->row(0) -= -rk.y() * d_th_.row(b);
  d->row(1) -= rk.x() * d_th_.row(b);
  AddLocalDerivative(anchor, -r_[b], d);
}

void LinkageWorkspace::AddLocalDerivative(int point, const Matrix2d& m,
                                          Eigen::Matrix<double, 2, Eigen::Dynamic>* d) const {
  const PointDefinition& def = *linkage_->points_[point];
  const double* gx = gradient_x_.data() + gradient_offset_x_[point];
  const int* cx = columns_x_.data() + gradient_offset_x_[point];
  for (std::size_t k = 0; k < def.x.dependencies().size(); ++k) {
    if (cx[k] >= 0) d->col(cx[k]) += m.col(0) * gx[k];
  }
  const double* gy = gradient_y_.data() + gradient_offset_y_[point];
  const int* cy = columns_y_.data() + gradient_offset_y_[point];
  for (std::size_t k = 0; k < def.y.dependencies().size(); ++k) {
    if (cy[k] >= 0) d->col(cy[k]) += m.col(1) * gy[k];
  }
}

void LinkageWorkspace::ScatterColumns(const double* compact, double* full) const {
  if (all_active_) {
    std::copy_n(compact, np_, full);
    return;
  }
  std::fill_n(full, np_, 0.0);
  for (int c = 0; c < nact_; ++c) full[parameter_of_column_[c]] = compact[c];
}

// ---------------------------------------------------------------------------------------------
// Motion along a path of the crank and the parameters (SolveMotion).

Termination SolveMotion(const Linkage& L, const Eigen::Ref<const VectorX>& p, double crank_angle,
                        double crank_rate, double crank_acceleration,
                        const Eigen::Ref<const VectorX>& parameter_rate,
                        const Eigen::Ref<const VectorX>& parameter_acceleration,
                        LinkageWorkspace* wsp) {
  PRIMER_DEMAND(wsp != nullptr);
  LinkageWorkspace& ws = *wsp;
  PRIMER_THROW_UNLESS(parameter_rate.size() == ws.nact_ &&
                          parameter_acceleration.size() == ws.nact_,
                      "linkage SolveMotion: parameter rates and accelerations have sizes ",
                      parameter_rate.size(), " and ", parameter_acceleration.size(),
                      ", the workspace differentiates ", ws.nact_, " parameters");
  // Positions, and at unit crank rate the crank partials h_φ.
  const Termination t =
      Linkage::SolveImpl(L, nullptr, p, crank_angle, 1.0, 0.0, /*with_derivatives=*/false, &ws);
  if (t != Termination::kConverged) return t;
  const int nl = L.num_links();
  const int na = L.num_angles();
  for (int i = 0; i < na; ++i) ws.out_crank_partial_[i] = ws.out_rate_[i];

  // Local points' motion: l̇ = g ṗ, l̈ = g p̈ + ṗᵀ H ṗ over the differentiated columns (g the
  // coordinate's gradient; H ṗ by central differences of g along ṗ where it is not affine).
  double reach = 0.0;
  for (int c = 0; c < ws.nact_; ++c) {
    const int i = ws.parameter_of_column_[c];
    const double size = L.mechanism_.parameters[i].dimension == Dimension::kAngle
                            ? std::max(std::abs(p[i]), 1.0)
                            : std::max(std::abs(p[i]), ws.length_scale_);
    reach = std::max(reach, std::abs(parameter_rate[c]) / size);
  }
  const double h = reach > 0.0 ? 1e-4 / reach : 1.0;
  // Only the coordinates that read a differentiated parameter move; the others' entries stay 0
  // (set so with the columns).
  for (const int coordinate : ws.moving_coordinates_) {
    const int i = coordinate / 2, axis = coordinate % 2;
    const PointDefinition& def = *L.points_[i];
    const Expression& e = axis == 0 ? def.x : def.y;
    const int offset = axis == 0 ? ws.gradient_offset_x_[i] : ws.gradient_offset_y_[i];
    const double* g = (axis == 0 ? ws.gradient_x_.data() : ws.gradient_y_.data()) + offset;
    const int* cols = (axis == 0 ? ws.columns_x_.data() : ws.columns_y_.data()) + offset;
    const std::size_t nd = e.dependencies().size();
    double gp[Expression::kMaxDependencies], gm[Expression::kMaxDependencies];
    const bool curved = !(axis == 0 ? ws.affine_x_[i] : ws.affine_y_[i]) && reach > 0.0;
    if (curved) {
      ws.probe_p_ = p;
      for (int c = 0; c < ws.nact_; ++c)
        ws.probe_p_[ws.parameter_of_column_[c]] += h * parameter_rate[c];
      e.Evaluate(ws.probe_p_, gp);
      ws.probe_p_ = p;
      for (int c = 0; c < ws.nact_; ++c)
        ws.probe_p_[ws.parameter_of_column_[c]] -= h * parameter_rate[c];
      e.Evaluate(ws.probe_p_, gm);
    }
    double rate = 0.0, acceleration = 0.0;
    for (std::size_t k = 0; k < nd; ++k) {
      const int c = cols[k];
      if (c < 0) continue;
      rate += g[k] * parameter_rate[c];
      acceleration += g[k] * parameter_acceleration[c];
      if (curved) acceleration += (gp[k] - gm[k]) / (2.0 * h) * parameter_rate[c];
    }
    ws.local_rate_[i][axis] = rate;
    ws.local_acceleration_[i][axis] = acceleration;
  }

  // A point's velocity and acceleration on its body, its local vector moving too:
  // v = ȯ + θ̇ perp(R l) + R l̇,  a = ö + θ̈ perp(R l) - θ̇² R l + 2 θ̇ perp(R l̇) + R l̈.
  struct Motion {
    Vector2d v, a;
  };
  auto point_motion = [&](const Linkage::BodyPoint& bp) {
    const int b = bp.body;
    const Matrix2d& r = ws.r_[b];
    const Vector2d rl = r * ws.local_[bp.point], rld = r * ws.local_rate_[bp.point];
    const double w = ws.thd_[b];
    return Motion{ws.od_[b] + w * Perp(rl) + rld,
                  ws.odd_[b] + ws.thdd_[b] * Perp(rl) - w * w * rl + 2.0 * w * Perp(rld) +
                      r * ws.local_acceleration_[bp.point]};
  };
  // The origin o = K - R k of a body pinned at K (motion `k`) by its local point `point`.
  auto set_origin = [&](int b, int point, const Motion& k) {
    const Matrix2d& r = ws.r_[b];
    const Vector2d rk = r * ws.local_[point], rkd = r * ws.local_rate_[point];
    const double w = ws.thd_[b];
    ws.od_[b] = k.v - w * Perp(rk) - rkd;
    ws.odd_[b] = k.a - ws.thdd_[b] * Perp(rk) + w * w * rk - 2.0 * w * Perp(rkd) -
                 r * ws.local_acceleration_[point];
  };

  // The crank about its ground pivot.
  {
    const Linkage::CrankStep& c = L.crank_;
    ws.thd_[c.body] = crank_rate;
    ws.thdd_[c.body] = crank_acceleration;
    set_origin(c.body, c.crank_point, point_motion(c.ground_point));
  }
  for (int step_id : L.step_order_) {
    if (step_id >= 0) {
      const Linkage::DyadStep& d = L.dyads_[step_id];
      const int A = d.body_a, B = d.body_b;
      const Motion k1 = point_motion(d.k1), k2 = point_motion(d.k2);
      const Matrix2d& ra = ws.r_[A];
      const Matrix2d& rb = ws.r_[B];
      const Vector2d wa = ra * (ws.local_[d.a_j] - ws.local_[d.a1]);
      const Vector2d wb = rb * (ws.local_[d.b_j] - ws.local_[d.b2]);
      const Vector2d wad = ra * (ws.local_rate_[d.a_j] - ws.local_rate_[d.a1]);
      const Vector2d wbd = rb * (ws.local_rate_[d.b_j] - ws.local_rate_[d.b2]);
      const Vector2d wadd = ra * (ws.local_acceleration_[d.a_j] - ws.local_acceleration_[d.a1]);
      const Vector2d wbdd = rb * (ws.local_acceleration_[d.b_j] - ws.local_acceleration_[d.b2]);
      // M = [perp(wA), -perp(wB)] and its inverse (as in the solve; Solve checked det).
      const double det = wa.y() * wb.x() - wa.x() * wb.y();
      Matrix2d minv;
      minv << -wb.x(), -wb.y(), -wa.x(), -wa.y();
      minv *= 1.0 / det;
      const Vector2d rates = minv * (k2.v - k1.v + wbd - wad);
      const double wA = rates.x(), wB = rates.y();
      const Vector2d accels =
          minv * (k2.a - k1.a + wA * wA * wa - wB * wB * wb - 2.0 * wA * Perp(wad) +
                  2.0 * wB * Perp(wbd) + wbdd - wadd);
      ws.thd_[A] = wA;
      ws.thd_[B] = wB;
      ws.thdd_[A] = accels.x();
      ws.thdd_[B] = accels.y();
      set_origin(A, d.a1, k1);
      set_origin(B, d.b2, k2);
    } else {
      // A Newton group: Φ_q (q̇, q̈) = -(known bodies' point motion and the unknown bodies'
      // own local terms), with the Jacobian factored by the solve at this configuration.
      const int n = -step_id - 1;
      const Linkage::NewtonStep& step = L.newton_[n];
      VectorX& res = ws.residual_[n];
      const int nb = static_cast<int>(step.bodies.size());
      // Unknown bodies first at zero velocity: their points' motion is then the local terms
      // alone (R l̇ and R l̈), which join the right-hand side.
      for (int b : step.bodies) {
        ws.od_[b].setZero();
        ws.thd_[b] = 0.0;
      }
      for (std::size_t e = 0; e < step.joints.size(); ++e) {
        const auto& jt = step.joints[e];
        res.segment<2>(2 * e) = -(point_motion(jt.a).v - point_motion(jt.b).v);
      }
      VectorX& qd = ws.qd_[n];
      qd = ws.lu_[n].solve(res);
      for (int i = 0; i < nb; ++i) {
        ws.od_[step.bodies[i]] = qd.segment<2>(3 * i);
        ws.thd_[step.bodies[i]] = qd[3 * i + 2];
      }
      // Accelerations: the same with the unknown bodies' accelerations zero (their points'
      // centripetal, Coriolis and local terms join the right-hand side).
      for (int b : step.bodies) {
        ws.odd_[b].setZero();
        ws.thdd_[b] = 0.0;
      }
      for (std::size_t e = 0; e < step.joints.size(); ++e) {
        const auto& jt = step.joints[e];
        res.segment<2>(2 * e) = -(point_motion(jt.a).a - point_motion(jt.b).a);
      }
      VectorX& qdd = ws.qdd_[n];
      qdd = ws.lu_[n].solve(res);
      for (int i = 0; i < nb; ++i) {
        ws.odd_[step.bodies[i]] = qdd.segment<2>(3 * i);
        ws.thdd_[step.bodies[i]] = qdd[3 * i + 2];
      }
    }
  }
  for (int i = 0; i < nl; ++i) {
    ws.out_rate_[i] = ws.thd_[i + 1];
    ws.out_acceleration_[i] = ws.thdd_[i + 1];
  }
  for (std::size_t r = 0; r < L.mechanism_.relative_angles.size(); ++r) {
    const RelativeAngle& rel = L.mechanism_.relative_angles[r];
    const int i = nl + static_cast<int>(r);
    ws.out_rate_[i] = ws.out_rate_[rel.plus_link] - ws.out_rate_[rel.minus_link];
    ws.out_acceleration_[i] =
        ws.out_acceleration_[rel.plus_link] - ws.out_acceleration_[rel.minus_link];
    ws.out_crank_partial_[i] =
        ws.out_crank_partial_[rel.plus_link] - ws.out_crank_partial_[rel.minus_link];
  }
  for (int i = 0; i < na; ++i) {
    if (!std::isfinite(ws.out_rate_[i]) || !std::isfinite(ws.out_acceleration_[i])) {
      ws.solved_ = false;
      ws.failed_group_ = -1;
      ws.failure_ = ::primer::internal::Concatenate(
          "linkage SolveMotion: non-finite rate or acceleration of ", L.angle_names_[i],
          " at crank angle ", RadiansToDegrees(crank_angle), " deg");
      return Termination::kNumericalFailure;
    }
  }
  ws.solved_motion_ = true;
  return Termination::kConverged;
}

// ---------------------------------------------------------------------------------------------
// Second-order derivatives along a direction (SolveCurvature).

namespace {

using internal::TaylorJetN;
// Chord Newton steps per group: each raises the order of the error by one, and the highest
// order carried is 3 (ε² times a parameter infinitesimal).
constexpr int kChordSteps = 3;

template <int N>
[[gnu::always_inline]] inline TaylorJetN<N> TConstant(double v) {
  TaylorJetN<N> t{};
  t.c[0] = v;
  return t;
}
template <int N>
[[gnu::always_inline]] inline TaylorJetN<N> operator+(const TaylorJetN<N>& a,
                                                      const TaylorJetN<N>& b) {
  TaylorJetN<N> r;
  for (int i = 0; i < 3; ++i) r.c[i] = a.c[i] + b.c[i];
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < N; ++k) r.g[i][k] = a.g[i][k] + b.g[i][k];
  }
  return r;
}
template <int N>
[[gnu::always_inline]] inline TaylorJetN<N> operator-(const TaylorJetN<N>& a,
                                                      const TaylorJetN<N>& b) {
  TaylorJetN<N> r;
  for (int i = 0; i < 3; ++i) r.c[i] = a.c[i] - b.c[i];
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < N; ++k) r.g[i][k] = a.g[i][k] - b.g[i][k];
  }
  return r;
}
template <int N>
[[gnu::always_inline]] inline TaylorJetN<N> operator-(const TaylorJetN<N>& a) {
  return TConstant<N>(0.0) - a;
}
template <int N>
[[gnu::always_inline]] inline TaylorJetN<N> operator*(double s, const TaylorJetN<N>& a) {
  TaylorJetN<N> r;
  for (int i = 0; i < 3; ++i) r.c[i] = s * a.c[i];
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < N; ++k) r.g[i][k] = s * a.g[i][k];
  }
  return r;
}
// s a + t b, the common case (a Jacobian row times two unknowns).
template <int N>
[[gnu::always_inline]] inline TaylorJetN<N> Lin(double s, const TaylorJetN<N>& a, double t,
                                                const TaylorJetN<N>& b) {
  TaylorJetN<N> r;
  for (int i = 0; i < 3; ++i) r.c[i] = s * a.c[i] + t * b.c[i];
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < N; ++k) r.g[i][k] = s * a.g[i][k] + t * b.g[i][k];
  }
  return r;
}
template <int N>
[[gnu::always_inline]] inline TaylorJetN<N> operator*(const TaylorJetN<N>& a,
                                                      const TaylorJetN<N>& b) {
  TaylorJetN<N> r;
  r.c[0] = a.c[0] * b.c[0];
  r.c[1] = a.c[0] * b.c[1] + a.c[1] * b.c[0];
  r.c[2] = a.c[0] * b.c[2] + a.c[1] * b.c[1] + a.c[2] * b.c[0];
  for (int k = 0; k < N; ++k) {
    r.g[0][k] = a.c[0] * b.g[0][k] + a.g[0][k] * b.c[0];
    r.g[1][k] = a.c[0] * b.g[1][k] + a.c[1] * b.g[0][k] + a.g[0][k] * b.c[1] + a.g[1][k] * b.c[0];
    r.g[2][k] = a.c[0] * b.g[2][k] + a.c[1] * b.g[1][k] + a.c[2] * b.g[0][k] + a.g[0][k] * b.c[2] +
                a.g[1][k] * b.c[1] + a.g[2][k] * b.c[0];
  }
  return r;
}
template <int N>
[[gnu::always_inline]] inline bool AllFinite(const TaylorJetN<N>& a) {
  double sum = 0.0;
  for (int i = 0; i < 3; ++i) {
    sum += a.c[i] * 0.0;
    for (int k = 0; k < N; ++k) sum += a.g[i][k] * 0.0;
  }
  return sum == 0.0;
}

template <int N>
struct TVec {
  TaylorJetN<N> x, y;
};
template <int N>
[[gnu::always_inline]] inline TVec<N> operator+(const TVec<N>& a, const TVec<N>& b) {
  return {a.x + b.x, a.y + b.y};
}
template <int N>
[[gnu::always_inline]] inline TVec<N> operator-(const TVec<N>& a, const TVec<N>& b) {
  return {a.x - b.x, a.y - b.y};
}
template <int N>
[[gnu::always_inline]] inline TVec<N> operator*(const Matrix2d& m, const TVec<N>& v) {
  return {Lin(m(0, 0), v.x, m(0, 1), v.y), Lin(m(1, 0), v.x, m(1, 1), v.y)};
}
template <int N>
[[gnu::always_inline]] inline TVec<N> operator*(const TaylorJetN<N>& s, const TVec<N>& v) {
  return {s * v.x, s * v.y};
}
template <int N>
[[gnu::always_inline]] inline TVec<N> TPerp(const TVec<N>& v) {
  return {-v.y, v.x};
}
// The rotation by the nilpotent increment n (cos n, sin n) applied to v.
// q x for q of degree >= 2 (c0 = c1 = 0, no g0), e.g. n²/2 of a nilpotent n.
template <int N>
[[gnu::always_inline]] inline TaylorJetN<N> MulDegree2(const TaylorJetN<N>& q,
                                                       const TaylorJetN<N>& x) {
  TaylorJetN<N> r;
  r.c[0] = r.c[1] = 0.0;
  r.c[2] = q.c[2] * x.c[0];
  for (int k = 0; k < N; ++k) {
    r.g[0][k] = 0.0;
    r.g[1][k] = q.g[1][k] * x.c[0];
    r.g[2][k] = q.g[2][k] * x.c[0] + q.c[2] * x.g[0][k] + q.g[1][k] * x.c[1];
  }
  return r;
}
// a x for a nilpotent a (c0 = 0).
template <int N>
[[gnu::always_inline]] inline TaylorJetN<N> MulNilpotent(const TaylorJetN<N>& a,
                                                         const TaylorJetN<N>& x) {
  TaylorJetN<N> r;
  r.c[0] = 0.0;
  r.c[1] = a.c[1] * x.c[0];
  r.c[2] = a.c[1] * x.c[1] + a.c[2] * x.c[0];
  for (int k = 0; k < N; ++k) {
    r.g[0][k] = a.g[0][k] * x.c[0];
    r.g[1][k] = a.c[1] * x.g[0][k] + a.g[0][k] * x.c[1] + a.g[1][k] * x.c[0];
    r.g[2][k] = a.c[1] * x.g[1][k] + a.c[2] * x.g[0][k] + a.g[0][k] * x.c[2] + a.g[1][k] * x.c[1] +
                a.g[2][k] * x.c[0];
  }
  return r;
}
// For a nilpotent angle increment n: q = 1 - cos n = n²/2 and s = sin n = n - n³/6, exact as
// n⁴ = 0 here (n³ has only its ε² δ part, 3 c1² g0).
template <int N>
[[gnu::always_inline]] inline void HalfSquareSin(const TaylorJetN<N>& n, TaylorJetN<N>* q,
                                                 TaylorJetN<N>* s) {
  const double c1 = n.c[1], c2 = n.c[2];
  q->c[0] = q->c[1] = 0.0;
  q->c[2] = 0.5 * c1 * c1;
  *s = n;
  for (int k = 0; k < N; ++k) {
    q->g[0][k] = 0.0;
    q->g[1][k] = c1 * n.g[0][k];
    q->g[2][k] = c1 * n.g[1][k] + c2 * n.g[0][k];
    s->g[2][k] -= 0.5 * c1 * c1 * n.g[0][k];
  }
}
// Accumulating forms, written straight into the result (no temporaries): r += s a,
// r += s a b, and the same for a nilpotent a and for a of degree >= 2.
template <int N>
[[gnu::always_inline]] inline void Axpy(double s, const TaylorJetN<N>& a, TaylorJetN<N>* r) {
  for (int i = 0; i < 3; ++i) r->c[i] += s * a.c[i];
  for (int i = 0; i < 3; ++i) {
    for (int k = 0; k < N; ++k) r->g[i][k] += s * a.g[i][k];
  }
}
template <int N>
[[gnu::always_inline]] inline void MulAdd(double s, const TaylorJetN<N>& a, const TaylorJetN<N>& b,
                                          TaylorJetN<N>* r) {
  const double a0 = s * a.c[0], a1 = s * a.c[1], a2 = s * a.c[2];
  r->c[0] += a0 * b.c[0];
  r->c[1] += a0 * b.c[1] + a1 * b.c[0];
  r->c[2] += a0 * b.c[2] + a1 * b.c[1] + a2 * b.c[0];
  for (int k = 0; k < N; ++k) {
    const double g0 = s * a.g[0][k], g1 = s * a.g[1][k], g2 = s * a.g[2][k];
    r->g[0][k] += a0 * b.g[0][k] + g0 * b.c[0];
    r->g[1][k] += a0 * b.g[1][k] + a1 * b.g[0][k] + g0 * b.c[1] + g1 * b.c[0];
    r->g[2][k] +=
        a0 * b.g[2][k] + a1 * b.g[1][k] + a2 * b.g[0][k] + g0 * b.c[2] + g1 * b.c[1] + g2 * b.c[0];
  }
}
template <int N>
[[gnu::always_inline]] inline void MulNilpotentAdd(double s, const TaylorJetN<N>& a,
                                                   const TaylorJetN<N>& x, TaylorJetN<N>* r) {
  const double a1 = s * a.c[1], a2 = s * a.c[2];
  r->c[1] += a1 * x.c[0];
  r->c[2] += a1 * x.c[1] + a2 * x.c[0];
  for (int k = 0; k < N; ++k) {
    const double g0 = s * a.g[0][k], g1 = s * a.g[1][k], g2 = s * a.g[2][k];
    r->g[0][k] += g0 * x.c[0];
    r->g[1][k] += a1 * x.g[0][k] + g0 * x.c[1] + g1 * x.c[0];
    r->g[2][k] += a1 * x.g[1][k] + a2 * x.g[0][k] + g0 * x.c[2] + g1 * x.c[1] + g2 * x.c[0];
  }
}
template <int N>
[[gnu::always_inline]] inline void MulDegree2Add(double s, const TaylorJetN<N>& q,
                                                 const TaylorJetN<N>& x, TaylorJetN<N>* r) {
  const double q2 = s * q.c[2];
  r->c[2] += q2 * x.c[0];
  for (int k = 0; k < N; ++k) {
    const double g1 = s * q.g[1][k];
    r->g[1][k] += g1 * x.c[0];
    r->g[2][k] += s * q.g[2][k] * x.c[0] + q2 * x.g[0][k] + g1 * x.c[1];
  }
}
// The rotation by n applied to v: (1 - q) v + s perp(v).
template <int N>
[[gnu::always_inline]] inline TVec<N> Turn(const TaylorJetN<N>& q, const TaylorJetN<N>& s,
                                           const TVec<N>& v) {
  TVec<N> r = v;
  MulDegree2Add(-1.0, q, v.x, &r.x);
  MulNilpotentAdd(-1.0, s, v.y, &r.x);
  MulDegree2Add(-1.0, q, v.y, &r.y);
  MulNilpotentAdd(1.0, s, v.x, &r.y);
  return r;
}

}  // namespace

Termination SolveCurvature(const Linkage& L, const Eigen::Ref<const VectorX>& direction,
                           LinkageWorkspace* wsp, bool with_gradients, bool with_rates) {
  PRIMER_DEMAND(wsp != nullptr);
  LinkageWorkspace& ws = *wsp;
  PRIMER_THROW_UNLESS(ws.solved_,
                      "linkage SolveCurvature: the workspace holds no successful "
                      "Solve of mechanism '",
                      L.mechanism_.name, "'");
  PRIMER_THROW_UNLESS(!ws.solved_motion_,
                      "linkage SolveCurvature: the workspace's last solve was SolveMotion (total "
                      "rates); Solve again first");
  PRIMER_THROW_UNLESS(direction.size() == ws.nact_, "linkage SolveCurvature: direction has size ",
                      direction.size(), ", the workspace differentiates ", ws.nact_, " parameters");
  // One pass per block of columns with gradients; one without them (values only).
  auto pass = [&](auto columns, auto* storage) -> Termination {
    constexpr int N = decltype(columns)::value;
    const int nb = L.num_links() + 1;
    const int npoints = static_cast<int>(L.points_.size());
    using T = TaylorJetN<N>;
    T* body = storage;                                // 8 per body
    T* local = storage + 8 * nb;                      // 2 per point
    enum { kN = 0, kOx, kOy, kW, kVx, kVy, kQ, kS };  // kQ = 1 - cos n, kS = sin n
    auto B = [&](int b, int field) -> T& { return body[8 * b + field]; };
    const VectorX& p = ws.evaluated_at_;

    // Step for the gradient differences of non-affine coordinates: 1e-4 of each parameter's size.
    double reach = 0.0;
    for (int c = 0; c < ws.nact_; ++c) {
      const int i = ws.parameter_of_column_[c];
      const double size = L.mechanism_.parameters[i].dimension == Dimension::kAngle
                              ? std::max(std::abs(p[i]), 1.0)
                              : std::max(std::abs(p[i]), ws.length_scale_);
      reach = std::max(reach, std::abs(direction[c]) / size);
    }
    const double h = reach > 0.0 ? 1e-4 / reach : 1.0;

    if constexpr (N > 0) {
      ws.out_d_angle_along_.setZero();
      if (with_rates) {
        ws.out_d_rate_along_.setZero();
      } else {
        ws.out_d_rate_along_.setConstant(std::numeric_limits<double>::quiet_NaN());
      }
      ws.out_d_curvature_.setZero();
    }
    const int nl = L.num_links();
    for (int block = 0; block < (N > 0 ? std::max(ws.nact_, 1) : 1); block += (N > 0 ? N : 1)) {
      // Local point coordinates along p + ε v.
      for (int i = 0; i < npoints; ++i) {
        const PointDefinition& def = *L.points_[i];
        for (int axis = 0; axis < 2; ++axis) {
          const Expression& e = axis == 0 ? def.x : def.y;
          const int offset = axis == 0 ? ws.gradient_offset_x_[i] : ws.gradient_offset_y_[i];
          const double* g = (axis == 0 ? ws.gradient_x_.data() : ws.gradient_y_.data()) + offset;
          const int* cols = (axis == 0 ? ws.columns_x_.data() : ws.columns_y_.data()) + offset;
          const bool affine = axis == 0 ? ws.affine_x_[i] : ws.affine_y_[i];
          const std::size_t nd = e.dependencies().size();
          T t = TConstant<N>(axis == 0 ? ws.local_[i].x() : ws.local_[i].y());
          if (!(axis == 0 ? ws.differentiated_x_[i] : ws.differentiated_y_[i])) {
            local[2 * i + axis] = t;  // reads no differentiated parameter: a constant
            continue;
          }
          double gp[Expression::kMaxDependencies], gm[Expression::kMaxDependencies];
          if (!affine) {
            ws.probe_p_ = p;
            for (int c = 0; c < ws.nact_; ++c)
              ws.probe_p_[ws.parameter_of_column_[c]] += h * direction[c];
            e.Evaluate(ws.probe_p_, gp);
            ws.probe_p_ = p;
            for (int c = 0; c < ws.nact_; ++c)
              ws.probe_p_[ws.parameter_of_column_[c]] -= h * direction[c];
            e.Evaluate(ws.probe_p_, gm);
          }
          for (std::size_t k = 0; k < nd; ++k) {
            const int c = cols[k];
            if (c < 0) continue;
            // Gradient along the line: g + ε g' + ε² g''/2.
            const double d1 = affine ? 0.0 : (gp[k] - gm[k]) / (2.0 * h);
            const double d2 = affine ? 0.0 : (gp[k] - 2.0 * g[k] + gm[k]) / (h * h);
            t.c[1] += g[k] * direction[c];
            t.c[2] += 0.5 * d1 * direction[c];
            if (c >= block && c < block + N) {
              t.g[0][c - block] = g[k];
              t.g[1][c - block] = d1;
              t.g[2][c - block] = 0.5 * d2;
            }
          }
          local[2 * i + axis] = t;
        }
      }
      auto local_point = [&](int i) { return TVec<N>{local[2 * i], local[2 * i + 1]}; };
      struct TKin {
        TVec<N> p, v, rk;
      };
      auto kin = [&](const Linkage::BodyPoint& bp) {
        const int b = bp.body;
        TKin k;
        if (b == 0) {  // a ground point: its local coordinates, at rest
          k.p = k.rk = local_point(bp.point);
          k.v = TVec<N>{TConstant<N>(0.0), TConstant<N>(0.0)};
          return k;
        }
        k.rk = ws.r_[b] * local_point(bp.point);
        if (b != L.crank_.body) k.rk = Turn(B(b, kQ), B(b, kS), k.rk);  // the crank's n is 0
        k.p = TVec<N>{B(b, kOx), B(b, kOy)} + k.rk;
        if (!with_rates) return k;  // k.v is read only by the rates
        k.v = TVec<N>{B(b, kVx), B(b, kVy)};
        MulAdd(-1.0, B(b, kW), k.rk.y, &k.v.x);
        MulAdd(1.0, B(b, kW), k.rk.x, &k.v.y);
        return k;
      };
      // First-order terms of a body's angle and rate from the Solve's derivative rows.
      const bool seeded = ws.solved_derivatives_;
      auto seed = [&](int b, T* n, T* w) {
        const double* dth = ws.d_th_.row(b).data();
        const double* dthd = ws.d_thd_.row(b).data();
        double n1 = 0.0, w1 = 0.0;
        for (int c = 0; c < ws.nact_; ++c) {
          n1 += dth[c] * direction[c];
          w1 += dthd[c] * direction[c];
        }
        n->c[1] = n1;
        w->c[1] = w1;
        for (int k = 0; k < N; ++k) {
          const bool column = block + k < ws.nact_;
          n->g[0][k] = column ? dth[block + k] : 0.0;
          w->g[0][k] = column ? dthd[block + k] : 0.0;
        }
      };
      // Ground and crank: angles independent of p.
      for (int b : {0, L.crank_.body}) {  // every other body is written by its group
        for (int f = 0; f < 8; ++f) B(b, f) = TConstant<N>(0.0);
      }
      {
        const Linkage::CrankStep& c = L.crank_;
        const TVec<N> ra = ws.r_[c.body] * local_point(c.crank_point);
        const TVec<N> o = local_point(c.ground_point.point) - ra;
        const T w = TConstant<N>(ws.thd_[c.body]);
        const TVec<N> v = TVec<N>{TConstant<N>(0.0), TConstant<N>(0.0)} - w * TPerp(ra);
        B(c.body, kOx) = o.x;
        B(c.body, kOy) = o.y;
        B(c.body, kW) = w;
        B(c.body, kVx) = v.x;
        B(c.body, kVy) = v.y;
      }
      for (int step_id : L.step_order_) {
        if (step_id >= 0) {
          const Linkage::DyadStep& d = L.dyads_[step_id];
          const int A = d.body_a, Bb = d.body_b;
          const TKin k1 = kin(d.k1), k2 = kin(d.k2);
          const TVec<N> w0a = ws.r_[A] * (local_point(d.a_j) - local_point(d.a1));
          const TVec<N> w0b = ws.r_[Bb] * (local_point(d.b_j) - local_point(d.b2));
          // The double Jacobian M = [perp(wA), -perp(wB)] of the converged solve, inverted.
          const Vector2d wa = ws.r_[A] * (ws.local_[d.a_j] - ws.local_[d.a1]);
          const Vector2d wb = ws.r_[Bb] * (ws.local_[d.b_j] - ws.local_[d.b2]);
          const double det = wa.y() * wb.x() - wa.x() * wb.y();
          Matrix2d minv;
          minv << -wb.x(), -wb.y(), -wa.x(), -wa.y();
          minv /= det;
          // Start from the exact first-order terms when the Solve computed them (one chord
          // step fewer), else from n = 0, where the first step needs no rotation.
          T na = TConstant<N>(0.0), nbb = TConstant<N>(0.0), qa, sa, qb, sb;
          T va = TConstant<N>(ws.thd_[A]), vb = TConstant<N>(ws.thd_[Bb]);
          int first = 0;
          if (seeded) {
            seed(A, &na, &va);
            seed(Bb, &nbb, &vb);
            first = 1;
          }
          TVec<N> ga = w0a, gb = w0b;
          for (int it = first; it <= kChordSteps; ++it) {
            if (it > 0) {
              HalfSquareSin(na, &qa, &sa);
              HalfSquareSin(nbb, &qb, &sb);
              ga = Turn(qa, sa, w0a);
              gb = Turn(qb, sb, w0b);
            }
            if (it == kChordSteps) break;
            TVec<N> res = k1.p;
            Axpy(1.0, ga.x, &res.x);
            Axpy(1.0, ga.y, &res.y);
            Axpy(-1.0, k2.p.x, &res.x);
            Axpy(-1.0, k2.p.y, &res.y);
            Axpy(-1.0, gb.x, &res.x);
            Axpy(-1.0, gb.y, &res.y);
            Axpy(-minv(0, 0), res.x, &na);
            Axpy(-minv(0, 1), res.y, &na);
            Axpy(-minv(1, 0), res.x, &nbb);
            Axpy(-minv(1, 1), res.y, &nbb);
            na.c[0] = nbb.c[0] = 0.0;  // the double solve is the expansion point
          }
          B(A, kN) = na;
          B(A, kQ) = qa;
          B(A, kS) = sa;
          B(Bb, kN) = nbb;
          B(Bb, kQ) = qb;
          B(Bb, kS) = sb;
          const TVec<N> rka = Turn(qa, sa, ws.r_[A] * local_point(d.a1));
          const TVec<N> rkb = Turn(qb, sb, ws.r_[Bb] * local_point(d.b2));
          const TVec<N> oa = k1.p - rka, ob = k2.p - rkb;
          B(A, kOx) = oa.x;
          B(A, kOy) = oa.y;
          B(Bb, kOx) = ob.x;
          B(Bb, kOy) = ob.y;
          if (!with_rates) continue;  // the angles' terms never read the rates
          // Rates: the velocity loop equation K̇1 + θ̇A perp(wA) - K̇2 - θ̇B perp(wB) = 0 is
          // linear in them, with the same M.
          for (int it = first; it < kChordSteps; ++it) {
            TVec<N> res = k1.v;
            MulAdd(-1.0, va, ga.y, &res.x);
            MulAdd(1.0, va, ga.x, &res.y);
            Axpy(-1.0, k2.v.x, &res.x);
            Axpy(-1.0, k2.v.y, &res.y);
            MulAdd(1.0, vb, gb.y, &res.x);
            MulAdd(-1.0, vb, gb.x, &res.y);
            Axpy(-minv(0, 0), res.x, &va);
            Axpy(-minv(0, 1), res.y, &va);
            Axpy(-minv(1, 0), res.x, &vb);
            Axpy(-minv(1, 1), res.y, &vb);
            va.c[0] = ws.thd_[A];
            vb.c[0] = ws.thd_[Bb];
          }
          // ȯ = K̇ - θ̇ perp(R k).
          TVec<N> ova = k1.v, ovb = k2.v;
          MulAdd(1.0, va, rka.y, &ova.x);
          MulAdd(-1.0, va, rka.x, &ova.y);
          MulAdd(1.0, vb, rkb.y, &ovb.x);
          MulAdd(-1.0, vb, rkb.x, &ovb.y);
          B(A, kW) = va;
          B(A, kVx) = ova.x;
          B(A, kVy) = ova.y;
          B(Bb, kW) = vb;
          B(Bb, kVx) = ovb.x;
          B(Bb, kVy) = ovb.y;
        } else {
          // Newton group: chord steps on the full loop equations with the converged LU.
          const int n = -step_id - 1;
          const Linkage::NewtonStep& step = L.newton_[n];
          const auto& lu = ws.lu_[n];
          MatrixX& rhs = ws.taylor_rhs_[n];
          MatrixX& sol = ws.taylor_sol_[n];
          const int ngb = static_cast<int>(step.bodies.size());
          for (int i = 0; i < ngb; ++i) {
            const int b = step.bodies[i];
            // From n = 0 (no increment), as the dyads without a seed: the result does not
            // depend on what an earlier pass left in this storage.
            B(b, kN) = B(b, kQ) = B(b, kS) = TConstant<N>(0.0);
            B(b, kOx) = TConstant<N>(ws.o_[b].x());
            B(b, kOy) = TConstant<N>(ws.o_[b].y());
            B(b, kW) = TConstant<N>(ws.thd_[b]);
            B(b, kVx) = TConstant<N>(ws.od_[b].x());
            B(b, kVy) = TConstant<N>(ws.od_[b].y());
          }
          auto pack = [&](int row, const T& t) {
            for (int i = 0; i < 3; ++i) {
              rhs(row, i) = t.c[i];
              for (int k = 0; k < N; ++k) rhs(row, 3 + i * N + k) = t.g[i][k];
            }
          };
          auto unpack_subtract = [&](int row, T* t) {
            for (int i = 1; i < 3; ++i) t->c[i] -= sol(row, i);
            for (int i = 0; i < 3; ++i) {
              for (int k = 0; k < N; ++k) t->g[i][k] -= sol(row, 3 + i * N + k);
            }
          };
          for (int pass = 0; pass < (with_rates ? 2 : 1); ++pass) {
            const bool velocity = pass == 1;
            for (int it = 0; it < kChordSteps; ++it) {
              for (std::size_t e = 0; e < step.joints.size(); ++e) {
                const TKin ka = kin(step.joints[e].a), kb = kin(step.joints[e].b);
                const TVec<N> r = velocity ? ka.v - kb.v : ka.p - kb.p;
                pack(2 * static_cast<int>(e), r.x);
                pack(2 * static_cast<int>(e) + 1, r.y);
              }
              sol = lu.solve(rhs);
              for (int i = 0; i < ngb; ++i) {
                const int b = step.bodies[i];
                unpack_subtract(3 * i, &B(b, velocity ? kVx : kOx));
                unpack_subtract(3 * i + 1, &B(b, velocity ? kVy : kOy));
                unpack_subtract(3 * i + 2, &B(b, velocity ? kW : kN));
                if (!velocity) HalfSquareSin(B(b, kN), &B(b, kQ), &B(b, kS));
              }
            }
          }
        }
      }
      // Outputs: 2 c[2] is the second derivative along v; g[1], 2 g[2] its parameter gradients.
      auto write = [&](int i, const T& th, const T& w) {
        if (block == 0) {
          ws.out_curvature_[i] = 2.0 * th.c[2];
          ws.out_curvature_rate_[i] =
              with_rates ? 2.0 * w.c[2] : std::numeric_limits<double>::quiet_NaN();
        }
        for (int k = 0; k < N && block + k < ws.nact_; ++k) {
          const int param = ws.parameter_of_column_[block + k];
          ws.out_d_angle_along_(i, param) = th.g[1][k];
          if (with_rates) ws.out_d_rate_along_(i, param) = w.g[1][k];
          ws.out_d_curvature_(i, param) = 2.0 * th.g[2][k];
        }
        return AllFinite(th) && (!with_rates || AllFinite(w));
      };
      bool finite = true;
      for (int i = 0; i < nl; ++i) finite = write(i, B(i + 1, kN), B(i + 1, kW)) && finite;
      for (std::size_t r = 0; r < L.mechanism_.relative_angles.size(); ++r) {
        const RelativeAngle& rel = L.mechanism_.relative_angles[r];
        finite =
            write(nl + static_cast<int>(r), B(rel.plus_link + 1, kN) - B(rel.minus_link + 1, kN),
                  B(rel.plus_link + 1, kW) - B(rel.minus_link + 1, kW)) &&
            finite;
      }
      if (!finite) return Termination::kNumericalFailure;
    }
    return Termination::kConverged;
  };
  if (with_gradients) {
    return pass(std::integral_constant<int, internal::kTaylorBlock>{}, ws.taylor_.data());
  }
  return pass(std::integral_constant<int, 0>{}, ws.taylor_values_.data());
}

}  // namespace primer::linkage
