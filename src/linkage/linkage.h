#pragma once

/// @file
/// The kinematics engine: a Mechanism compiled into an ordered solve plan, solved at one crank
/// angle at a time for positions, rates, accelerations and the derivatives of every link angle
/// and rate with respect to every named parameter.
///
/// Method. The crank is placed first. Then, in dependency order, every RRR dyad — two unknown
/// links A and B pinned together at J, A pinned to a known point K1 and B to a known point K2 —
/// is solved in closed form (J is an intersection of the circles |J-K1| = |uA|, |J-K2| = |uB|)
/// on the assembly branch fixed at construction, then polished by Newton on its loop equation
///   g = K1 + R(θA) uA - K2 - R(θB) uB = 0,                                   (1)
/// and checked by the residual |g|. Links that do not decompose into dyads form one group
/// solved by Newton on the full loop equations in (x, y, θ) per link, continued from the last
/// solution. Rates, accelerations and parameter derivatives follow from differentiating (1)
/// (or the group's equations) once more: each is one solve with the same 2x2 (or group)
/// Jacobian M = [perp(wA), -perp(wB)], wA = R(θA) uA, wB = R(θB) uB (implicit function
/// theorem). M is singular exactly when the dyad is at a dead point (wA parallel to wB).
///
/// Transmission angle of a dyad: the acute angle between its two links at their common joint,
/// asin(|wA x wB| / (|wA| |wB|)), in [0, 90] deg; 90 is ideal, 0 is a dead point.

#include <string>
#include <string_view>
#include <vector>

#include <Eigen/LU>

#include "common/eigen_types.h"
#include "common/termination.h"
#include "linkage/mechanism.h"

namespace primer::linkage {

/// Row-major matrix: one contiguous row of parameter derivatives per (sample, angle).
using RowMajorMatrixX = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

struct LinkageOptions {
  /// Largest loop-closure residual (m) accepted at a solved configuration, > 0. Closed-form
  /// dyads with one Newton polish reach ~1e-17 m on Aerobat-sized linkages.
  double residual_tolerance_m = 1e-10;
  /// Newton iterations allowed per group and configuration (>= 1). Continuation from the last
  /// sample converges in 2-4; more only helps with coarse steps.
  int max_newton_iterations = 30;
  /// A dyad whose transmission angle drops below this (deg, in (0, 90)) is reported as near a
  /// singularity (still solved).
  double singularity_warning_deg = 10.0;
  /// Solve all links after the crank as one Newton group even where dyads apply. A
  /// cross-check of the closed-form path, and the path for mechanisms without dyads. Slower.
  bool force_newton = false;

  /// True if every field is in range; else false with `why` naming field, value and rule.
  bool IsValid(std::string* why) const;
};

/// One step of the solve plan.
struct SolveGroup {
  enum class Kind { kCrank, kDyad, kNewton };
  Kind kind = Kind::kCrank;
  /// "crank", "dyad coupler-humerus", "newton group {rod4, rocker, ...}".
  std::string name;
  std::vector<int> links;   ///< Link indices (into Mechanism::links) solved by this group.
  std::vector<int> joints;  ///< Joint indices (into Mechanism::joints) it closes.
};

class Linkage;
class LinkageWorkspace;

namespace internal {
/// Block of differentiated columns one SolveCurvature pass carries (a plant has 3 sites).
inline constexpr int kTaylorBlock = 3;
/// A second-order Taylor polynomial c[0] + c[1] ε + c[2] ε² whose coefficients carry
/// gradients g[k] over a block of differentiated columns: exact arithmetic modulo ε³ and
/// products of two parameter infinitesimals (SolveCurvature).
template <int N>
struct TaylorGradients {
  double v[3][N];
  double* operator[](int i) { return v[i]; }
  const double* operator[](int i) const { return v[i]; }
};
/// Values only (N = 0): no storage, so a values-only pass moves 3 doubles per quantity, not 6
/// more of unused gradient; its loops over the N columns never read it.
template <>
struct TaylorGradients<0> {
  double* operator[](int) const { return nullptr; }
};
template <int N>
struct TaylorJetN {
  double c[3];
  [[no_unique_address]] TaylorGradients<N> g;
};
using TaylorJet = TaylorJetN<kTaylorBlock>;
/// Solve (below) that writes the output derivative rows straight into `d_angle_rows` and
/// `d_rate_rows` (num_angles rows of num_parameters, contiguous) instead of the workspace's
/// d_angle / d_rate, which are then left as they were: what ComputeGait uses to fill its rows
/// without a copy. Null pointers: the workspace's rows, exactly Solve.
Termination SolveInto(const Linkage& linkage, const Eigen::Ref<const VectorX>& p,
                      double crank_angle, double crank_rate, double crank_acceleration,
                      bool with_derivatives, LinkageWorkspace* workspace, double* d_angle_rows,
                      double* d_rate_rows);
}  // namespace internal

/// An immutable compiled mechanism. Thread-safe to share; each thread needs its own
/// LinkageWorkspace.
class Linkage {
 public:
  /// Checks the topology (exactly one degree of freedom, the crank pinned to the ground),
  /// builds the solve plan, and picks each dyad's assembly branch at the reference crank angle
  /// with the mechanism's parameter values (the branch nearest the links' initial_deg; the
  /// counter-clockwise one if none is given).
  /// @throws primer::Error for an invalid topology, invalid options, or a mechanism that does
  /// not assemble at its reference crank angle (the message names the dyad).
  explicit Linkage(Mechanism mechanism, const LinkageOptions& options = {});

  const Mechanism& mechanism() const { return mechanism_; }
  const LinkageOptions& options() const { return options_; }
  int num_parameters() const { return static_cast<int>(mechanism_.parameters.size()); }
  /// Moving links (the crank included).
  int num_links() const { return static_cast<int>(mechanism_.links.size()); }
  /// Output angles: every link angle in file order, then the relative angles.
  int num_angles() const { return static_cast<int>(angle_names_.size()); }
  const std::vector<std::string>& angle_names() const { return angle_names_; }
  /// Index of an output angle by its name ("shoulder") or its link's name ("humerus").
  /// @throws primer::Error listing the known names.
  int AngleIndex(std::string_view name) const;
  /// Index of a parameter by name. @throws primer::Error listing the known names.
  int ParameterIndex(std::string_view name) const;
  /// The mechanism's parameter values (SI).
  const VectorX& nominal_parameters() const { return nominal_parameters_; }
  const std::vector<SolveGroup>& groups() const { return groups_; }
  /// Number of dyads (the columns of Gait::transmission_deg), in solve order.
  int num_dyads() const { return static_cast<int>(dyads_.size()); }
  /// Name of dyad d ("dyad coupler-humerus").
  const std::string& dyad_name(int d) const { return groups_[dyads_[d].group].name; }

 private:
  friend class LinkageWorkspace;
  friend Termination Solve(const Linkage&, const Eigen::Ref<const VectorX>&, double, double,
                           double, bool, LinkageWorkspace*);
  friend Termination SolveCurvature(const Linkage&, const Eigen::Ref<const VectorX>&,
                                    LinkageWorkspace*, bool, bool);
  friend Termination SolveMotion(const Linkage&, const Eigen::Ref<const VectorX>&, double, double,
                                 double, const Eigen::Ref<const VectorX>&,
                                 const Eigen::Ref<const VectorX>&, LinkageWorkspace*);
  friend Termination internal::SolveInto(const Linkage&, const Eigen::Ref<const VectorX>&,
                                         double, double, double, bool, LinkageWorkspace*,
                                         double*, double*);

  // A point of a body, as indices into the flattened point tables.
  struct BodyPoint {
    int body = 0;   // 0 = ground, i + 1 = link i
    int point = 0;  // global point id
  };
  struct CrankStep {
    int body = 0;
    BodyPoint ground_point;  // on the ground
    int crank_point = 0;     // global id of the crank's pivot point
  };
  struct DyadStep {
    int group = 0;
    int body_a = 0, body_b = 0;
    BodyPoint k1, k2;       // known points
    int a1 = 0, a_j = 0;    // A's points at K1 and at J
    int b_j = 0, b2 = 0;    // B's points at J and at K2
    double sigma = 1.0;     // assembly branch: sign of cross(K2 - K1, J - K1)
    // Known points on bodies placed by an earlier dyad: that dyad's export slot (their
    // derivative rows, written by it), or -1 (ground, crank, Newton bodies: from the origin).
    int k_slot[2] = {-1, -1};
  };
  // A point of a dyad-placed body that a later dyad reads as a known point: the dyad that
  // places the body writes the point's position and velocity derivative rows directly (from
  // its own known point `anchor` on the same body), so such bodies need no origin rows.
  struct ExportSlot {
    int dyad = 0;
    int side = 0;    // 0: the dyad's link A (anchored at K1), 1: link B (at K2)
    int point = 0;   // global point id
    int anchor = 0;  // a1 or b2 of the dyad
  };
  struct NewtonJoint {
    BodyPoint a, b;
  };
  struct NewtonStep {
    int group = 0;
    std::vector<int> bodies;            // unknown bodies, in unknown order
    std::vector<int> unknown_of_body;   // body -> position in `bodies`, or -1
    std::vector<NewtonJoint> joints;
    VectorX reference_q;                // (x, y, θ) per body at the reference configuration
  };

  void BuildPlan();
  // Solves with mode selection: when `reference` is non-null, dyads pick their assembly branch
  // and Newton groups their reference configuration, written into *reference.
  static Termination SolveImpl(const Linkage& linkage, Linkage* reference,
                               const Eigen::Ref<const VectorX>& p, double crank_angle,
                               double crank_rate, double crank_acceleration,
                               bool with_derivatives, LinkageWorkspace* ws,
                               double* d_angle_rows = nullptr, double* d_rate_rows = nullptr);
  int GlobalPoint(const PointReference& ref) const;

  Mechanism mechanism_;
  LinkageOptions options_;
  VectorX nominal_parameters_;
  std::vector<std::string> angle_names_;
  std::vector<SolveGroup> groups_;
  std::vector<int> point_offset_;  // body -> first global point id
  std::vector<const PointDefinition*> points_;  // global point id -> definition
  CrankStep crank_;
  std::vector<DyadStep> dyads_;
  std::vector<NewtonStep> newton_;
  std::vector<int> step_order_;  // solve order after the crank: >= 0 dyad d, < 0 newton -(n+1)
  std::vector<double> reference_angles_;  // per body, at the reference configuration
  // Per body: whether its origin derivative rows must be kept up to date (the crank, Newton
  // bodies and bodies a Newton group reads); the others get them only on request
  // (PointPositionDerivative). Points later dyads read come from export slots.
  std::vector<char> needs_origin_;
  std::vector<ExportSlot> exports_;
  // Per body solved in a dyad: that dyad and the side (0: link A, anchored at K1; 1: link B,
  // anchored at K2); -1 for the ground, the crank and Newton bodies.
  std::vector<int> dyad_of_body_, side_of_body_;
};

/// Scratch memory and the results of the last Solve, sized once from a Linkage. Not
/// thread-safe; one per thread. Holds a reference to nothing: it may outlive the Linkage only
/// if it is not used again with another one.
class LinkageWorkspace {
 public:
  explicit LinkageWorkspace(const Linkage& linkage);

  /// Output angle i (Linkage::angle_names()), its rate and acceleration: rad, rad/s, rad/s².
  double angle(int i) const { return out_angle_[i]; }
  double rate(int i) const { return out_rate_[i]; }
  double acceleration(int i) const { return out_acceleration_[i]; }
  /// (cos, sin) of output angle i, as the solve found them (a dyad's rotation comes from its
  /// link vectors, not from the angle): a caller that needs the rotation need not take sin and
  /// cos of angle(i) again.
  Vector2d unit(int i) const;
  /// After SolveMotion: ∂θ_i/∂φ (rad per rad of crank), the rate at unit crank rate with the
  /// parameters held; after Solve it equals rate(i) / crank rate (not kept: read rate(i)).
  double crank_partial(int i) const { return out_crank_partial_[i]; }
  /// d angle(i) / d p and d rate(i) / d p: rows of size num_parameters (valid only after a
  /// Solve with derivatives).
  auto d_angle(int i) const { return out_d_angle_.row(i); }
  auto d_rate(int i) const { return out_d_rate_.row(i); }
  /// Transmission angle (deg, [0, 90]) of dyad d at the last solve.
  double transmission_deg(int d) const;
  /// Largest loop-closure residual (m) over all joints at the last solve.
  double residual_m() const { return residual_m_; }
  /// After a failed Solve: the group that failed (index into Linkage::groups()) and why.
  int failed_group() const { return failed_group_; }
  const std::string& failure() const { return failure_; }

  /// Plane position (m) and velocity (m/s) of a named point of a link or the ground.
  /// @throws primer::Error for an unknown body or point name.
  Vector2d PointPosition(std::string_view body, std::string_view point) const;
  Vector2d PointVelocity(std::string_view body, std::string_view point) const;
  /// d position / d p of a point (2 x num_parameters), after a Solve with derivatives.
  void PointPositionDerivative(std::string_view body, std::string_view point,
                               Matrix2X* derivative) const;

  /// After SolveCurvature along the direction v (ṗ for a primer velocity), for output angle i:
  /// vᵀ (∂²θ_i/∂p²) v (rad per unit of v squared) and the same for its rate, vᵀ (∂²θ̇_i/∂p²) v.
  double curvature(int i) const { return out_curvature_[i]; }
  double curvature_rate(int i) const { return out_curvature_rate_[i]; }
  /// Rows of size num_parameters (0 outside the differentiated parameters): (∂²θ_i/∂p²) v,
  /// the derivative of d_angle(i) along v; and ∂/∂p (vᵀ (∂²θ_i/∂p²) v) at fixed v.
  auto d_angle_along(int i) const { return out_d_angle_along_.row(i); }
  /// The same for the rate (with gradients and rates): (∂²θ̇_i/∂p²) v, the derivative of
  /// d_rate(i) along v (NaN after a pass without rates). Half the gradient of curvature_rate
  /// in v, so a plant gets (∂²θ̇/∂p²) ṗ from the one pass along ṗ instead of polarizing the
  /// quadratic form over pairs of sites.
  auto d_rate_along(int i) const { return out_d_rate_along_.row(i); }
  auto d_curvature(int i) const { return out_d_curvature_.row(i); }

  /// The differentiated parameters (SetDerivativeParameters), in the order SolveCurvature
  /// reads its direction.
  const std::vector<int>& derivative_parameters() const { return parameter_of_column_; }

  /// Restricts the parameter derivatives of later Solves to these parameter indices (e.g. only
  /// the primer sites, which is all a plant needs): the work scales with their number. The
  /// derivative rows keep one column per parameter; the others read 0. All parameters by
  /// default. Allocates (call it once, not per solve).
  /// @throws primer::Error for an index out of range or listed twice.
  void SetDerivativeParameters(const std::vector<int>& parameters);

 private:
  friend Termination Solve(const Linkage&, const Eigen::Ref<const VectorX>&, double, double,
                           double, bool, LinkageWorkspace*);
  friend Termination SolveCurvature(const Linkage&, const Eigen::Ref<const VectorX>&,
                                    LinkageWorkspace*, bool, bool);
  friend Termination SolveMotion(const Linkage&, const Eigen::Ref<const VectorX>&, double, double,
                                 double, const Eigen::Ref<const VectorX>&,
                                 const Eigen::Ref<const VectorX>&, LinkageWorkspace*);
  friend Termination internal::SolveInto(const Linkage&, const Eigen::Ref<const VectorX>&,
                                         double, double, double, bool, LinkageWorkspace*,
                                         double*, double*);
  friend class Linkage;
  // One entry of a point's (or a dyad link vector's) gradient in the differentiated columns:
  // d x / d p_col and d y / d p_col.
  struct GradEntry {
    int col = 0;
    double gx = 0.0, gy = 0.0;
  };
  // One term of an entry: sign * gradient_x_[src] (y = 0) or gradient_y_[src] (y = 1).
  struct GradTerm {
    int src = 0;
    int y = 0;
    double sign = 1.0;
  };
  // Lays out grad_entries_ and their terms for the differentiated columns (when they are set).
  void BuildGradStructure();
  // Fills the entries' values and the ground rows from gradient_x_/gradient_y_ (after the local
  // points are evaluated; no allocation).
  void FillGradEntries();
  Linkage::BodyPoint Find(std::string_view body, std::string_view point) const;
  // d += m * d(local point)/dp, in the differentiated columns (2 x ncols_).
  void AddLocalDerivative(int point, const Matrix2d& m,
                          Eigen::Matrix<double, 2, Eigen::Dynamic>* d) const;
  // full (np_) = compact (differentiated columns) scattered to parameter positions, zeros
  // elsewhere.
  void ScatterColumns(const double* compact, double* full) const;

  const Linkage* linkage_ = nullptr;  // only for name lookups in the accessors above
  int np_ = 0;
  // Differentiated parameters: nact_ of them, in columns 0..nact_-1 of the derivative rows,
  // padded to ncols_ (a multiple of 2) for the row kernels.
  int nact_ = 0;
  int ncols_ = 0;
  bool all_active_ = true;  // every parameter, in order (the output needs no scatter)
  std::vector<int> column_of_parameter_, parameter_of_column_;
  std::vector<int> columns_x_, columns_y_;  // per point dependency, its column or -1
  // The local points' gradients as merged (x, y) lists over the differentiated columns: point i
  // at [grad_begin_[i], grad_begin_[i + 1]); then per dyad d its link vectors
  // uA = a_j - a1 (list npoints + 2d) and uB = b_j - b2 (npoints + 2d + 1), then the export
  // slots' q - anchor (npoints + 2 ndyads + e). Laid out when the columns are set; entry e sums
  // grad_terms_[grad_term_begin_[e] ..  grad_term_begin_[e + 1]).
  std::vector<GradEntry> grad_entries_;
  std::vector<int> grad_begin_;
  std::vector<GradTerm> grad_terms_;
  std::vector<int> grad_term_begin_;
  // Derivative rows are zero beyond these (padded) widths: per body, and per dyad the width its
  // kernels run over (the columns its known points and link vectors can reach).
  std::vector<int> body_width_, dyad_width_;
  std::vector<double> dyad_length_;  // per dyad |uA|, |uB| at the evaluated parameters
  // Export slots' rows (Linkage::ExportSlot): 4 per slot (δP x, y, δṖ x, y), zero beyond the
  // width of the dyad that writes them.
  RowMajorMatrixX export_rows_;
  // Ground points' rows, the same layout, set with the local points (they do not move).
  RowMajorMatrixX ground_rows_;
  // d(origin)/dp of body b (2 x ncols_) in the differentiated columns, rebuilt from the dyads
  // where the solver keeps no origin rows (PointPositionDerivative).
  void OriginDerivative(int b, Eigen::Matrix<double, 2, Eigen::Dynamic>* d) const;
  // Local points (SI) and the parameters they were evaluated at.
  VectorX evaluated_at_;
  bool evaluated_ = false;
  // Per parameter k the point coordinates (2 i + axis) that read it:
  // readers_[reader_begin_[k] .. reader_begin_[k + 1]); Solve's scratch to collect the ones a
  // parameter change makes stale, each once.
  std::vector<int> reader_begin_, readers_;
  std::vector<char> coordinate_dirty_;
  std::vector<int> dirty_coordinates_;
  // The gradient entries (and ground rows) lag the local points until a solve with
  // derivatives fills them.
  bool grad_entries_stale_ = true;
  double length_scale_ = 1e-3;  // largest local coordinate (m), for round-off targets
  std::vector<Vector2d> local_;
  std::vector<double> gradient_x_, gradient_y_;  // flattened per point, Expression order
  std::vector<int> gradient_offset_x_, gradient_offset_y_;
  // Body kinematics; index 0 is the ground.
  std::vector<Vector2d> o_, od_, odd_;
  std::vector<double> th_, thd_, thdd_;
  std::vector<Matrix2d> r_;  // rotation of each body, kept equal to Rot(th_)
  RowMajorMatrixX d_th_, d_thd_;  // bodies x np
  RowMajorMatrixX d_o_, d_od_;    // 2 bodies x np (rows 2b, 2b+1)
  // Scratch rows for dyads.
  RowMajorMatrixX scratch_;  // 12 x np
  // Newton groups: unknowns, Jacobian, right-hand sides.
  std::vector<VectorX> q_;
  std::vector<MatrixX> jacobian_;
  std::vector<Eigen::PartialPivLU<MatrixX>> lu_;
  std::vector<VectorX> residual_, qd_, qdd_;
  std::vector<MatrixX> rhs_p_;  // equations x np
  std::vector<MatrixX> dq_, dqd_;
  // SolveCurvature: whether each point coordinate is affine in the differentiated parameters
  // (its higher derivatives along them vanish), found when they are set; a parameter vector
  // for the others' gradient differences; Taylor scratch (linkage.cc lays it out).
  std::vector<char> affine_x_, affine_y_;
  // ... and whether it reads any differentiated parameter at all (else it is a constant there).
  std::vector<char> differentiated_x_, differentiated_y_;
  VectorX probe_p_;
  std::vector<internal::TaylorJet> taylor_;
  std::vector<internal::TaylorJetN<0>> taylor_values_;
  // Per Newton group: equations x (3 + 3 kTaylorBlock), one column per Taylor-Jet entry.
  std::vector<MatrixX> taylor_rhs_, taylor_sol_;
  // SolveMotion: each point's local velocity and acceleration along the parameters' path, and
  // the coordinates (2 i + axis) that read a differentiated parameter (the others stay 0).
  std::vector<int> moving_coordinates_;
  std::vector<Vector2d> local_rate_, local_acceleration_;
  VectorX out_crank_partial_;
  bool solved_motion_ = false;       // the last solve was SolveMotion (total rates)
  bool solved_ = false;              // the last Solve succeeded
  bool solved_derivatives_ = false;  // ... and computed the first derivatives
  // Outputs.
  VectorX out_curvature_, out_curvature_rate_;
  RowMajorMatrixX out_d_angle_along_, out_d_rate_along_, out_d_curvature_;
  VectorX out_angle_, out_rate_, out_acceleration_;
  RowMajorMatrixX out_d_angle_, out_d_rate_;
  // Per dyad |sin| of the transmission angle at the last solve (-1 before any): the angle is
  // taken (asin) only when asked for, as a plant never does.
  std::vector<double> transmission_sine_;
  double residual_m_ = -1.0;
  int failed_group_ = -1;
  std::string failure_;
};

/// Solves the mechanism at one crank angle (rad) with crank rate (rad/s) and crank
/// acceleration (rad/s²), for parameter values `p` (size num_parameters, SI). With
/// `with_derivatives`, also the derivatives of every angle and rate with respect to every
/// parameter. Results are in `workspace`. Newton groups continue from the workspace's last
/// solution (the reference configuration on first use). Does not allocate, except to write
/// the failure message.
/// @return kConverged, or kInfeasible if a dyad cannot close or a Newton group fails to
/// converge at this crank angle (workspace->failure() names the group, the crank angle and
/// the gap), or kNumericalFailure for a non-finite result.
Termination Solve(const Linkage& linkage, const Eigen::Ref<const VectorX>& p,
                  double crank_angle, double crank_rate, double crank_acceleration,
                  bool with_derivatives, LinkageWorkspace* workspace);

/// Second-order parameter derivatives along a direction, at the configuration of the last
/// successful Solve (the same workspace, parameters and crank angle and rate; with or without
/// first derivatives). `direction` v has one entry per differentiated parameter, in the order
/// of workspace->derivative_parameters() (e.g. the primer velocities ṗ of a plant's sites).
/// Fills curvature, curvature_rate, d_angle_along and d_curvature: exactly what differencing
/// d_angle and d_rate along v, and curvature across p, would give, without extra solves.
///
/// Method: every quantity of the solve is carried as a second-order Taylor polynomial in ε
/// along p + ε v whose coefficients are first-order Jets over the differentiated parameters,
/// i.e. exact arithmetic modulo ε³ and products of two parameter infinitesimals. Each dyad and
/// Newton group is re-solved in that arithmetic by chord Newton steps with the double Jacobian
/// of the converged solve; every step raises the order of the remaining error by one, so three
/// steps give the exact coefficients (two after a Solve with first derivatives, which give the
/// first order of each dyad exactly). The angles' increments use
/// cos n = 1 - n²/2, sin n = n - n³/6 of the nilpotent increment n (exact here): no
/// transcendental calls. Point coordinates affine in the differentiated parameters (lengths,
/// "-L3b*cos(alpha3)" in L3b) contribute no higher derivatives; any other coordinate's are
/// central differences of its exact gradient (relative error ~1e-8).
/// `with_gradients` false: only curvature and curvature_rate (d_angle_along and d_curvature are
/// left as they were), about a quarter of the work. `with_rates` false: the rates are not
/// carried (curvature_rate reads NaN), only the angles' terms, which are bitwise those of a pass
/// with rates (they never read the rates): all a plant's double right-hand side needs. Does not
/// allocate.
/// @return kConverged, or kNumericalFailure for a non-finite result.
/// @throws primer::Error if the workspace holds no successful Solve or `direction` has the
///   wrong size.
Termination SolveCurvature(const Linkage& linkage, const Eigen::Ref<const VectorX>& direction,
                           LinkageWorkspace* workspace, bool with_gradients = true,
                           bool with_rates = true);

/// Positions and the motion along a path on which the crank and the differentiated parameters
/// (LinkageWorkspace::SetDerivativeParameters, e.g. a plant's primer lengths) move together:
/// crank rate φ̇ and acceleration φ̈, parameter rates ṗ (`parameter_rate`) and accelerations p̈
/// (`parameter_acceleration`), one entry per differentiated parameter in the order of
/// workspace->derivative_parameters(). Afterwards rate(i) and acceleration(i) are the total time
/// derivatives
///   θ̇ = h_φ φ̇ + h_p ṗ,   θ̈ = h_φ φ̈ + h_p p̈ + h_φφ φ̇² + 2 φ̇ h_φp ṗ + ṗᵀ h_pp ṗ,
/// crank_partial(i) = h_φ, and angle(i), unit(i), transmission and residual are those of Solve.
/// This is what a plant's double right-hand side reads (plant/plant_dynamics.h), without
/// derivative rows: one Solve without derivatives at unit crank rate, then one pass over the
/// plan with the local points moving, l̇ = (∂l/∂p) ṗ and l̈ = (∂l/∂p) p̈ + ṗᵀ (∂²l/∂p²) ṗ (zero
/// for a coordinate affine in the parameters; else the central difference of its exact gradient
/// along ṗ, as in SolveCurvature), differentiating each dyad's closure (1) twice in time:
///   M [θ̇A; θ̇B] = K̇2 - K̇1 + R_B u̇B - R_A u̇A,
///   M [θ̈A; θ̈B] = K̈2 - K̈1 + θ̇A² wA - θ̇B² wB - 2 θ̇A perp(R_A u̇A) + 2 θ̇B perp(R_B u̇B)
///                 + R_B üB - R_A üA,
/// and each Newton group's loop equations likewise with its factored Jacobian. Equal to Solve
/// with derivatives followed by SolveCurvature along ṗ (and along p̈ for its first order), to
/// round-off. Leaves no derivative rows, and SolveCurvature refuses the workspace until the
/// next Solve (its rates are the total ones). Does not allocate, except to write a failure.
/// @return as Solve. @throws primer::Error if a rate vector has the wrong size.
Termination SolveMotion(const Linkage& linkage, const Eigen::Ref<const VectorX>& p,
                        double crank_angle, double crank_rate, double crank_acceleration,
                        const Eigen::Ref<const VectorX>& parameter_rate,
                        const Eigen::Ref<const VectorX>& parameter_acceleration,
                        LinkageWorkspace* workspace);

}  // namespace primer::linkage
