#pragma once

/// @file
/// The outer design loop (issue 12, deliverable 2): a design vector over linkage geometry and
/// primer sites, a non-throwing factory from a candidate to a mechanism and a plant, the
/// objective and constraints NLopt sees, NLopt's algorithms with multi-start behind one
/// deterministic driver, and a Pareto archive. Validation of finalists (deliverable 3) is in
/// validation.h.
///
/// ## Design vector
/// A Candidate is (geometry, sites):
/// - geometry: one value per DesignSpace::geometry variable, in the mechanism file's unit of that
///   parameter (mm or deg), within [lower, upper];
/// - sites: indices into DesignSpace::candidate_sites, sorted ascending and distinct per wing:
///   k = sites_per_wing of them when `mirrored` (the same sites on both wings, the right wing the
///   mirror image), 2k when independent (left k, then right k).
/// Every other mechanism parameter keeps the baseline mechanism's value. A candidate site
/// without a primer range in the mechanism gets [p0 - h, p0 + h] (h: DesignSpace::
/// site_half_range_mm, or half the actuator's stroke: its travel centred on p0) so that a plant
/// can be built with it. A candidate's plant flies the screened actuator class: its primer rate
/// limit is the class's max_speed_mps (BuildPlantParameters).
///
/// ## Figures of one candidate (Evaluate), as implemented
/// The screening (sensitivity.h: ScreenSitesAt with the problem's SensitivityOptions, series
/// off) of the chosen sites at the candidate's parameters p, on the baseline plant's
/// SensitivityModel (the reference condition, masses and segment geometry are the baseline
/// plant's; plant-geometry parameters are refused as design variables, see DesignProblem).
/// The requirement M_req is the baseline's (fixed across candidates), so every candidate is
/// judged on the same correction.
/// - Objective W (J): the work per correction of the chosen sites sharing the correction
///   equally: each of the n chosen sites (n = k mirrored, 2k independent: n counts the sites
///   of one side's correction, so mirrored sites count once) produces M_req / n, so
///   W = (1/n) Σ_i W_i, W_i = M_req F̂_i / A_i the screened work per correction of site i.
///   With one site per wing this is that site's W_k. Lower is better.
/// - Constraints c_j ≤ 0 feasible (NLopt's convention), in this order (ConstraintNames()),
///   each scaled to be O(1):
///   0 closure:          -margin / margin_0, margin the signed closure margin (sensitivity.h;
///                       < 0 where the linkage cannot close), margin_0 the baseline's.
///   1 transmission:     (θ_req - θ_min) / θ_req, θ_min = asin(sqrt(max(margin, 0))) (deg), the
///                       least transmission angle over dyads and samples; θ_req the study's, or
///                       the baseline's own (21.5° for the Aerobat) when 0.
///   2 linearity:        max_i λ_i / linearity_tolerance - 1.
///   3 stroke:           max_i s_i / stroke_available_i - 1.
///   4 force:            max_i F̂_i / rated_force - 1 (the actuator class's rated force).
///   5 lift:             (L_0 - L) / (m g) - lift_tolerance: cycle-mean lift (both wings, N) no
///                       worse than the baseline's L_0 beyond a fraction of the weight m g.
///   6 thrust:           (T_0 - T) / (m g) - thrust_tolerance, the same for thrust.
///   7 shoulder_stroke:  ((S - S_0) / gait_tolerance_deg)² - 1: the shoulder (θ5) peak-to-peak
///                       over the cycle (deg) within ± gait_tolerance_deg of the baseline's.
///   8 fold:             the same for the fold, the peak-to-peak of θ6 - θ5 (deg).
///   9 crank_torque:     T̂ / T̂_0 - 1 - crank_torque_tolerance: T̂ the KS smooth peak
///                       (SmoothPeak, the screening's sharpness) over the cycle of the crank
///                       torque the wings' joint loads demand, τ(φ) = -2 Σ_j Q_j ∂θ_j/∂φ (both
///                       wings, mirror-equal; ∂θ/∂φ by periodic central differences of the
///                       sampled gait), T̂_0 the baseline's.
///  10 correction_time:  max_i (s_i / (n v_max)) f / N_c - 1: the time the actuator class needs
///                       to move the largest share of the correction at its speed limit v_max,
///                       in wingbeats (f the flapping frequency), against
///                       max_correction_wingbeats N_c: the n sites share the correction as the
///                       objective has them (each M_req / n, so a stroke s_i / n, all moving at
///                       once);
///                       -1 (inactive) when N_c = 0. A site with little authority needs a long
///                       stroke, which a slow self-locking servo covers only over several
///                       wingbeats: the closed loop then cannot make the correction that the
///                       requirement asks within one wingbeat (the MPC validation shows it).
///  11 gait_deviation:   D / D_max - 1, D the gait deviation of the Pareto figures (the RMS
///                       over the cycle of the shoulder and distal angle changes from the
///                       baseline gait, deg) and D_max the study's gait_deviation_tolerance_deg;
///                       -1 (inactive) when that is 0. Stroke and fold (7, 8) hold only the
///                       peak-to-peak: a reshaped linkage can keep both and still shift the
///                       gait in phase and shape (RMS 11-14 deg for the three- and four-site
///                       studies), and the trimmed orbit the free flights start from follows
///                       the gait (README, "Design studies").
///   A candidate that cannot be built or closed has closure from its margin where known and +1
///   for every other constraint.
/// - Pareto figures (ParetoFigures): authority Σ_i A_i (N·m per mm, higher better), peak holding
///   force max_i F̂_i (N, lower better) and gait deviation: the RMS over the cycle of the shoulder
///   and distal angle changes from the baseline gait (deg, lower better).
///
/// ## Optimizer (RunOptimizer)
/// NLopt on the unit box u ∈ [0, 1]^n, geometry = lower + u (upper - lower). The objective NLopt
/// sees is W / W_scale (SearchBox::objective_scale; the baseline's W at the same sites) or, for
/// a failed evaluation, OptimizerOptions::failure_objective. Algorithms that take inequality
/// constraints (GN_ISRES, LD_SLSQP, LD_CCSAQ, LD_MMA, LN_COBYLA) get them natively; the others
/// (GN_DIRECT_L, GN_CRS2_LM, G_MLSL_LDS, LN_BOBYQA) minimize f + penalty_weight Σ_j max(0, c_j)².
/// The run's best is the best evaluation the driver judges feasible (status kConverged, finite
/// W, every c_j ≤ constraint_tolerance). On an active constraint the penalty algorithms
/// approach from outside: CRS2, MLSL and BOBYQA end within 1 % of the optimum in the tests,
/// DIRECT_L's best feasible sample stays ~11 % above it (a global explorer, not a polisher).
/// Gradients (LD_* and a gradient-based local optimizer of G_MLSL_LDS): central differences of
/// the screening in u with step gradient_step (relative to the variable's range), every probe an
/// evaluation through the same hook (2n per gradient). No analytic second derivatives of the
/// linkage are used (the screening's derivative with respect to geometry would need them); the
/// central differences were measured against each other at several steps instead
/// (OptimizerOptions::gradient_step).
/// Determinism: a run depends only on (box, sites, options, start_index) and the sequence of
/// Evaluations the hook returns. Start 0 begins at the baseline geometry (clamped into the box),
/// start s > 0 at a point drawn from std::mt19937_64 seeded by (seed, s); NLopt's own generator
/// is seeded with nlopt_srand(seed + s) just before each optimize. Debian's libnlopt 2.7.1 keeps
/// that generator in thread-local storage (its mt19937 state sits in the library's TLS segment),
/// so runs on different threads do not disturb each other. NLopt result codes and exceptions map
/// to Termination (MapNloptResult).

#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/eigen_types.h"
#include "common/fields.h"
#include "common/termination.h"
#include "linkage/mechanism.h"
#include "plant/plant_model.h"
#include "sensitivity/sensitivity.h"

namespace primer::design {

/// A mechanism parameter the optimizer varies, in its file unit (mm or deg).
struct GeometryVariable {
  std::string name;    ///< mechanism parameter name (e.g. "L2a")
  double lower = 0.0;  ///< lower bound (file unit)
  double upper = 0.0;  ///< upper bound (file unit), > lower

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("name", &name).Required().Doc("mechanism parameter"));
    a->Visit(Field("lower", &lower).Required().Doc("lower bound (mm or deg, the file's unit)"));
    a->Visit(Field("upper", &upper).Required().Doc("upper bound (mm or deg), > lower"));
  }
};

/// What the optimizer may change.
struct DesignSpace {
  std::vector<GeometryVariable> geometry;    ///< continuous variables (may be empty)
  std::vector<std::string> candidate_sites;  ///< mechanism parameter names (length parameters)
  int sites_per_wing = 1;                    ///< k, in [1, candidate_sites.size()]
  /// true: the same sites on both wings (mirror image); false: left and right chosen apart.
  bool mirrored = true;
  /// Half-width (mm, >= 0) of the primer range given to a candidate site without one; 0: the
  /// actuator class's stroke, which is what the screening takes as the stroke available of a
  /// length site without a range (so the plant's range and the screening agree).
  double site_half_range_mm = 0.0;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("geometry", &geometry).Doc("mechanism parameters the optimizer varies"));
    a->Visit(Field("candidate_sites", &candidate_sites)
                 .Doc("mechanism length parameters a primer may take"));
    a->Visit(Field("sites_per_wing", &sites_per_wing).AtLeast(1).Doc("k"));
    a->Visit(Field("mirrored", &mirrored).Doc("the same sites on both wings"));
    a->Visit(Field("site_half_range_mm", &site_half_range_mm).NonNegative().Unit("mm")
                 .Doc("primer range half-width of a site without one; 0: half the actuator's "
                      "stroke (its travel centred on the nominal length)"));
  }

  /// True if usable (names are checked against a mechanism by DesignProblem); else false and
  /// "DesignSpace: <field> = <value>, must be <rule>".
  bool IsValid(std::string* why) const;
};

/// One design: geometry values (file units, one per DesignSpace::geometry) and site indices
/// (into DesignSpace::candidate_sites; k mirrored, 2k independent: left then right).
struct Candidate {
  std::vector<double> geometry;
  std::vector<int> sites;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("geometry", &geometry).Doc("one value per geometry variable (mm or deg)"));
    a->Visit(Field("sites", &sites).NonNegative().Doc("indices into candidate_sites"));
  }
};

/// Objective and constraint settings of a DesignProblem (file comment).
struct DesignOptions {
  /// Screening samples per cycle (>= 16) and of the re-solved cycles at p0 ± s (0: the same).
  int num_samples = 60;
  int stroke_samples = 0;
  /// The requirement M_req (N·m); 0 derives it from the baseline plant's roll inertia and
  /// roll_rate_to_stop_radps (sensitivity.h). Fixed across candidates.
  double requirement_nm = 0.0;
  double roll_rate_to_stop_radps = 6.0;  ///< ω0 (rad/s), > 0
  double peak_sharpness = 100.0;         ///< κ of the smooth peaks, > 0
  double linearity_tolerance = 0.1;      ///< largest λ of a feasible site, > 0
  /// Actuator class: a built-in name (sensitivity::BuiltinActuatorNames) or a file path.
  std::string actuator = "micro_servo";
  /// θ_req (deg, in [0, 90)): the least transmission angle allowed; 0: the baseline's own.
  double min_transmission_deg = 0.0;
  double lift_tolerance = 0.0;    ///< lift shortfall allowed, fraction of the weight, >= 0
  double thrust_tolerance = 0.0;  ///< thrust shortfall allowed, fraction of the weight, >= 0
  /// Shoulder stroke and fold within ± this (deg, > 0) of the baseline gait.
  double gait_tolerance_deg = 2.0;
  /// Peak crank torque allowed above the baseline's, relative (>= 0).
  double crank_torque_tolerance = 0.1;
  /// N_c (wingbeats, >= 0): the correction_time constraint's limit; 0: no limit.
  double max_correction_wingbeats = 0.0;
  /// D_max (deg, >= 0): the gait_deviation constraint's limit; 0: no limit.
  double gait_deviation_tolerance_deg = 0.0;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("num_samples", &num_samples).AtLeast(16).Doc("screening samples per cycle"));
    a->Visit(Field("stroke_samples", &stroke_samples).NonNegative()
                 .Doc("samples of the re-solved cycles at p0 ± s; 0: num_samples"));
    a->Visit(Field("requirement_nm", &requirement_nm).NonNegative().Unit("N*m")
                 .Doc("M_req; 0: from the baseline's roll inertia"));
    a->Visit(Field("roll_rate_to_stop_radps", &roll_rate_to_stop_radps).Positive().Unit("rad/s"));
    a->Visit(Field("peak_sharpness", &peak_sharpness).Positive());
    a->Visit(Field("linearity_tolerance", &linearity_tolerance).Positive());
    a->Visit(Field("actuator", &actuator).Doc("actuator class: built-in name or file"));
    a->Visit(Field("min_transmission_deg", &min_transmission_deg).AtLeast(0.0).Below(90.0)
                 .Unit("deg").Doc("least transmission angle; 0: the baseline's"));
    a->Visit(Field("lift_tolerance", &lift_tolerance).NonNegative()
                 .Doc("lift shortfall allowed, fraction of the weight"));
    a->Visit(Field("thrust_tolerance", &thrust_tolerance).NonNegative()
                 .Doc("thrust shortfall allowed, fraction of the weight"));
    a->Visit(Field("gait_tolerance_deg", &gait_tolerance_deg).Positive().Unit("deg")
                 .Doc("shoulder stroke and fold within this of the baseline"));
    a->Visit(Field("crank_torque_tolerance", &crank_torque_tolerance).NonNegative()
                 .Doc("peak crank torque allowed above the baseline's, relative"));
    a->Visit(Field("max_correction_wingbeats", &max_correction_wingbeats).NonNegative()
                 .Doc("wingbeats the actuator may take to move the stroke needed at its speed "
                      "limit; 0: no limit"));
    a->Visit(Field("gait_deviation_tolerance_deg", &gait_deviation_tolerance_deg).NonNegative()
                 .Unit("deg").Doc("RMS gait change from the baseline allowed; 0: no limit"));
  }

  /// True if usable; else false and "DesignOptions: <field> = <value>, must be <rule>".
  bool IsValid(std::string* why) const;
};

/// The screening figures of one chosen site.
struct SiteFigures {
  std::string name;                     ///< parameter name
  sensitivity::Side side = sensitivity::Side::kLeft;
  double work_j = -1.0;                 ///< W_i (J); inf if it has no authority
  double authority_nm_per_mm = -1.0;    ///< A_i
  double roll_per_mm = 0.0;             ///< signed ∂M̄x/∂p of its own wing (N·m per mm)
  double stroke_needed_mm = -1.0;       ///< s_i
  double stroke_available_mm = -1.0;
  double peak_force_n = -1.0;           ///< F̂_i
  double linearity = -1.0;              ///< λ_i
  bool feasible = false;                ///< the screening's verdict for the actuator class
  std::string verdict;                  ///< in words

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("name", &name));
    a->Visit(Field("side", &side).Enum({{"left", sensitivity::Side::kLeft},
                                        {"right", sensitivity::Side::kRight}}));
    a->Visit(Field("work_j", &work_j).AllowInfinity().AllowNan().Unit("J"));
    a->Visit(Field("authority_nm_per_mm", &authority_nm_per_mm).AllowInfinity().AllowNan().Unit("N*m/mm"));
    a->Visit(Field("roll_per_mm", &roll_per_mm).AllowInfinity().AllowNan().Unit("N*m/mm"));
    a->Visit(Field("stroke_needed_mm", &stroke_needed_mm).AllowInfinity().AllowNan().Unit("mm"));
    a->Visit(Field("stroke_available_mm", &stroke_available_mm).AllowInfinity().AllowNan().Unit("mm"));
    a->Visit(Field("peak_force_n", &peak_force_n).AllowInfinity().AllowNan().Unit("N"));
    a->Visit(Field("linearity", &linearity).AllowInfinity().AllowNan());
    a->Visit(Field("feasible", &feasible));
    a->Visit(Field("verdict", &verdict));
  }
};

/// Pareto figures (file comment).
struct ParetoFigures {
  double authority_nm_per_mm = -1.0;  ///< Σ_i A_i, higher is better
  double peak_force_n = -1.0;         ///< max_i F̂_i, lower is better
  double gait_deviation_deg = -1.0;   ///< RMS change of θ5, θ6 from the baseline, lower is better

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("authority_nm_per_mm", &authority_nm_per_mm).AllowInfinity().AllowNan().Unit("N*m/mm"));
    a->Visit(Field("peak_force_n", &peak_force_n).AllowInfinity().AllowNan().Unit("N"));
    a->Visit(Field("gait_deviation_deg", &gait_deviation_deg).AllowInfinity().AllowNan().Unit("deg"));
  }
};

/// The result of evaluating one candidate. Never thrown for a candidate that cannot be built
/// or closed: `status` and `reason` say what happened.
struct Evaluation {
  Candidate candidate;
  /// kConverged: screened; kInfeasible: the mechanism cannot be built (does not assemble at
  /// its reference crank angle, bad geometry) or cannot close over the cycle; kNumericalFailure:
  /// a non-finite figure.
  Termination status = Termination::kNotRun;
  std::string reason;  ///< why it failed ("" if it did not)
  /// W (J, file comment); +inf when status != kConverged.
  double objective = 0.0;
  /// c_j, size ConstraintNames().size(), ≤ 0 feasible.
  std::vector<double> constraints;
  bool feasible = false;  ///< status kConverged and every c_j ≤ 0
  ParetoFigures figures;
  std::vector<SiteFigures> sites;  ///< per chosen site, in candidate order
  // The physical figures behind the constraints (-1 / 0 if not computed).
  double closure_margin = 0.0;       ///< signed closure margin
  double min_transmission_deg = 0.0;  ///< θ_min
  double lift_n = 0.0, thrust_n = 0.0;  ///< cycle-mean, both wings
  double shoulder_stroke_deg = 0.0, fold_deg = 0.0;
  double peak_crank_torque_nm = 0.0;  ///< T̂
  double requirement_nm = 0.0;        ///< M_req used
  double time_s = -1.0;               ///< wall time of the evaluation

  /// Every field, for the results store (FieldsToJson / FieldsFromJson round-trip exactly:
  /// what a resumed study feeds the driver is what it recorded).
  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("candidate", &candidate));
    a->Visit(Field("status", &status).Enum(AllTerminations(), [](Termination t) { return ToString(t); }));
    a->Visit(Field("reason", &reason));
    a->Visit(Field("objective", &objective).AllowInfinity().AllowNan().Unit("J")
                 .Doc("work per correction W"));
    a->Visit(Field("constraints", &constraints).Doc("c_j <= 0 feasible, ConstraintNames order"));
    a->Visit(Field("feasible", &feasible));
    a->Visit(Field("figures", &figures));
    a->Visit(Field("sites", &sites));
    a->Visit(Field("closure_margin", &closure_margin).AllowInfinity().AllowNan());
    a->Visit(Field("min_transmission_deg", &min_transmission_deg).AllowInfinity().AllowNan().Unit("deg"));
    a->Visit(Field("lift_n", &lift_n).AllowInfinity().AllowNan().Unit("N"));
    a->Visit(Field("thrust_n", &thrust_n).AllowInfinity().AllowNan().Unit("N"));
    a->Visit(Field("shoulder_stroke_deg", &shoulder_stroke_deg).AllowInfinity().AllowNan().Unit("deg"));
    a->Visit(Field("fold_deg", &fold_deg).AllowInfinity().AllowNan().Unit("deg"));
    a->Visit(Field("peak_crank_torque_nm", &peak_crank_torque_nm).AllowInfinity().AllowNan().Unit("N*m"));
    a->Visit(Field("requirement_nm", &requirement_nm).AllowInfinity().AllowNan().Unit("N*m"));
    a->Visit(Field("time_s", &time_s).AllowInfinity().AllowNan().Unit("s"));
  }
};

/// Names of the constraints in Evaluation::constraints order (file comment).
const std::vector<std::string>& ConstraintNames();

/// The search box NLopt sees for one site choice: what RunOptimizer needs from a problem.
/// Tests build one directly for analytic objectives (the same driver code path).
struct SearchBox {
  std::vector<std::string> names;  ///< variable names (for messages)
  VectorX lower, upper;            ///< bounds, size n, lower < upper
  VectorX start;                   ///< start 0's point, size n, within the box
  int num_constraints = 0;         ///< size of Evaluation::constraints
  double objective_scale = 1.0;    ///< W / this is what NLopt minimizes, > 0
};

/// A candidate's mechanism: the baseline's with the candidate's geometry and site ranges.
struct BuiltMechanism {
  Termination status = Termination::kNotRun;  ///< kConverged or kInfeasible
  std::string reason;
  linkage::Mechanism mechanism;
};

/// A candidate's plant (DesignProblem::BuildPlant).
struct BuiltPlant {
  Termination status = Termination::kNotRun;  ///< kConverged or kInfeasible
  std::string reason;
  std::shared_ptr<const plant::PlantModel> model;  ///< set when kConverged
};

/// The problem: a baseline plant, a space and the options. Immutable after construction;
/// Evaluate is thread-safe (callable from several threads at once).
class DesignProblem {
 public:
  /// Builds the baseline plant (a copy of `plant`) and its screening model, checks the space
  /// against its mechanism and fixes the requirement from the baseline.
  /// @throws primer::Error for invalid options or space, a geometry variable or site that is
  ///   not a parameter of the plant's mechanism (listing the known ones), a plant-geometry
  ///   parameter (P5x, P5y, L3a, L3c, alpha3, L7a) as a geometry variable or site, an angle
  ///   parameter as a site, a site that is also a geometry variable, or a baseline plant that
  ///   cannot be built.
  DesignProblem(const plant::PlantParameters& plant, const DesignSpace& space,
                const DesignOptions& options);
  ~DesignProblem();
  DesignProblem(const DesignProblem&) = delete;
  DesignProblem& operator=(const DesignProblem&) = delete;

  const DesignSpace& space() const;
  const DesignOptions& options() const;
  /// The baseline plant (its parameters as given).
  const plant::PlantModel& baseline_plant() const;
  /// The screening options in effect (from DesignOptions, the requirement fixed).
  const sensitivity::SensitivityOptions& screening_options() const;
  /// Number of geometry variables n and of constraints.
  int num_variables() const;
  int num_constraints() const;
  /// The baseline geometry (file units), one per geometry variable.
  std::vector<double> BaselineGeometry() const;
  /// Every valid site choice (sorted, distinct per wing) in lexicographic order: C(m, k) when
  /// mirrored, C(m, k)² when independent (m candidate sites).
  std::vector<std::vector<int>> SiteChoices() const;
  /// The baseline's evaluation (BaselineGeometry) at these sites.
  Evaluation Baseline(const std::vector<int>& sites) const;
  /// The search box for a site choice: the geometry bounds, start at the baseline geometry
  /// clamped into the bounds, objective scale = the baseline's W at those sites (1 if it is not
  /// finite and positive).
  SearchBox Box(const std::vector<int>& sites) const;

  /// Evaluates a candidate (file comment). Thread-safe; never throws for a candidate that
  /// cannot be built or closed.
  /// @throws primer::Error only for a malformed candidate (wrong geometry size, a site index out
  ///   of range, sites not sorted and distinct) — bad input, not a numerical outcome.
  Evaluation Evaluate(const Candidate& candidate) const;

  /// The candidate's mechanism (geometry applied, every chosen site given a primer range).
  /// Never throws for a geometry that cannot be built: status kInfeasible and the reason.
  BuiltMechanism BuildMechanism(const Candidate& candidate) const;
  /// The candidate's plant parameters: the baseline's with BuildMechanism's mechanism, the
  /// chosen sites as primer_sites (the union of both sides when independent) and the primer
  /// rate limit of the screened actuator class (ActuatorClass::max_speed_mps; the plant file's
  /// time constant is kept): validation flies the class the design was screened for.
  /// @throws primer::Error if the mechanism cannot be built (call BuildMechanism first for the
  ///   reason without a throw).
  plant::PlantParameters BuildPlantParameters(const Candidate& candidate) const;
  /// The candidate's plant, built: never throws for a candidate whose mechanism or plant cannot
  /// be built (status kInfeasible and the reason).
  /// @throws primer::Error only for a malformed candidate.
  BuiltPlant BuildPlant(const Candidate& candidate) const;
  /// Site names of a candidate's sites ("L3b", ...), in candidate order.
  std::vector<std::string> SiteNames(const std::vector<int>& sites) const;

 private:
  struct Impl;
  Impl* impl_;
};

/// NLopt algorithms the driver accepts.
enum class Algorithm {
  kGnIsres,
  kGnDirectL,
  kGnCrs2Lm,
  kGMlslLds,  ///< needs local_algorithm
  kLdSlsqp,
  kLdCcsaq,
  kLdMma,
  kLnCobyla,
  kLnBobyqa,
};
/// NLopt's names: "GN_ISRES", "GN_DIRECT_L", "GN_CRS2_LM", "G_MLSL_LDS", "LD_SLSQP", "LD_CCSAQ",
/// "LD_MMA", "LN_COBYLA", "LN_BOBYQA".
std::string_view ToString(Algorithm algorithm);
/// @throws primer::Error naming the text and the valid names.
Algorithm AlgorithmFromString(std::string_view text);
/// True if NLopt handles inequality constraints for it natively (else the penalty).
bool TakesConstraints(Algorithm algorithm);
/// True if it uses gradients (LD_*).
bool UsesGradient(Algorithm algorithm);

/// Options of RunOptimizer (STYLE §3).
struct OptimizerOptions {
  Algorithm algorithm = Algorithm::kLnCobyla;
  /// Local optimizer of G_MLSL_LDS (any local one: LD_* or LN_*).
  Algorithm local_algorithm = Algorithm::kLnCobyla;
  /// Evaluations per start (> 0), gradient probes included.
  int max_evaluations = 200;
  /// Multi-start: starts per site choice (>= 1); RunMultiStart runs 0..starts-1.
  int starts = 1;
  /// Seed of the start points and of NLopt's generator (>= 0).
  int seed = 20240521;
  /// NLopt's stopping tolerances (> 0; relative on f and on u, the unit box).
  double relative_f_tolerance = 1e-6;
  double relative_x_tolerance = 1e-6;
  /// Constraint tolerance (>= 0): c_j ≤ this counts as satisfied, for NLopt's native
  /// constraints and for the driver's own feasibility judgement (the best point, the history),
  /// which does not read Evaluation::feasible. The constraints are O(1)-scaled, so 1e-4 is e.g.
  /// 0.002° of a 21.5° transmission angle; the penalty formulation's minimizer sits outside a
  /// constraint by about |∇f| / (2 penalty_weight |∇c|), inside 1e-4 at the default weight.
  double constraint_tolerance = 1e-4;
  /// Central-difference step in u (relative to each variable's range), in (0, 0.1]. Measured
  /// on the Aerobat (L5a, L2a and L4 over 4 mm ranges): the differences of W and of the
  /// constraints at steps 1e-4, 1e-5 and 1e-6 agree to 1e-7, 1e-9 and 1e-9 relative (truncation
  /// error above 1e-5, round-off below 1e-6), so 1e-5.
  double gradient_step = 1e-5;
  /// Objective NLopt sees for a failed evaluation (finite, > 0; in units of objective_scale).
  double failure_objective = 1e3;
  /// Weight of the quadratic constraint penalty for algorithms without constraints (>= 0):
  /// f + penalty_weight Σ_j max(0, c_j)².
  double penalty_weight = 1e4;
  /// Local optimizer of G_MLSL_LDS: evaluations per local search (> 0).
  int local_max_evaluations = 50;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("algorithm", &algorithm).Enum({{"GN_ISRES", Algorithm::kGnIsres},
                                    {"GN_DIRECT_L", Algorithm::kGnDirectL},
                                    {"GN_CRS2_LM", Algorithm::kGnCrs2Lm},
                                    {"G_MLSL_LDS", Algorithm::kGMlslLds},
                                    {"LD_SLSQP", Algorithm::kLdSlsqp},
                                    {"LD_CCSAQ", Algorithm::kLdCcsaq},
                                    {"LD_MMA", Algorithm::kLdMma},
                                    {"LN_COBYLA", Algorithm::kLnCobyla},
                                    {"LN_BOBYQA", Algorithm::kLnBobyqa}}).Doc("NLopt algorithm"));
    a->Visit(Field("local_algorithm", &local_algorithm).Enum({{"GN_ISRES", Algorithm::kGnIsres},
                                    {"GN_DIRECT_L", Algorithm::kGnDirectL},
                                    {"GN_CRS2_LM", Algorithm::kGnCrs2Lm},
                                    {"G_MLSL_LDS", Algorithm::kGMlslLds},
                                    {"LD_SLSQP", Algorithm::kLdSlsqp},
                                    {"LD_CCSAQ", Algorithm::kLdCcsaq},
                                    {"LD_MMA", Algorithm::kLdMma},
                                    {"LN_COBYLA", Algorithm::kLnCobyla},
                                    {"LN_BOBYQA", Algorithm::kLnBobyqa}})
                 .Doc("local optimizer of G_MLSL_LDS (LD_* or LN_*)"));
    a->Visit(Field("max_evaluations", &max_evaluations).AtLeast(1)
                 .Doc("evaluations per start, gradient probes included"));
    a->Visit(Field("starts", &starts).AtLeast(1).Doc("multi-start: starts per site choice"));
    a->Visit(Field("seed", &seed).NonNegative());
    a->Visit(Field("relative_f_tolerance", &relative_f_tolerance).Positive());
    a->Visit(Field("relative_x_tolerance", &relative_x_tolerance).Positive()
                 .Doc("on the unit box"));
    a->Visit(Field("constraint_tolerance", &constraint_tolerance).NonNegative());
    a->Visit(Field("gradient_step", &gradient_step).Above(0.0).AtMost(0.1)
                 .Doc("central-difference step, relative to each variable's range"));
    a->Visit(Field("failure_objective", &failure_objective).Positive()
                 .Doc("what NLopt sees for a failed evaluation (units of the baseline's W)"));
    a->Visit(Field("penalty_weight", &penalty_weight).NonNegative());
    a->Visit(Field("local_max_evaluations", &local_max_evaluations).AtLeast(1));
  }

  /// True if usable; else false and "OptimizerOptions: <field> = <value>, must be <rule>".
  bool IsValid(std::string* why) const;
};

/// The hook: evaluates a candidate (`evaluation_index` = 0, 1, ... within this run). The study
/// serves recorded evaluations here on --resume.
using EvaluateFunction = std::function<Evaluation(const Candidate& candidate, int evaluation_index)>;

/// What one start of the optimizer did (STYLE §3).
struct OptimizerRun {
  int start_index = -1;
  std::vector<int> sites;
  std::vector<double> start;  ///< starting geometry (file units)
  /// MapNloptResult of NLopt's result: kConverged (stopped on a tolerance with a feasible best
  /// point), kIterationLimit (max_evaluations reached with a feasible best point), kNoProgress
  /// (roundoff limited), kNumericalFailure (NLopt failure, invalid arguments, out of memory),
  /// kInfeasible (stopped on a tolerance or the limit with no feasible evaluation at all),
  /// kNotRun.
  Termination termination = Termination::kNotRun;
  std::string message;
  std::string backend_status;  ///< NLopt's result code name ("NLOPT_XTOL_REACHED", ...)
  int evaluations = 0;         ///< hook calls
  int best_index = -1;         ///< evaluation_index of the best feasible evaluation, or -1
  Evaluation best;             ///< that evaluation (or the least infeasible if none)
  /// Objective per evaluation in call order (W, J; inf for a failure) and whether it was
  /// feasible: the convergence history.
  std::vector<double> history;
  std::vector<bool> history_feasible;
  double wall_time_s = -1.0;

  bool IsUsable() const { return best_index >= 0; }
  std::string BriefReport() const;
};

/// Maps an NLopt result code (nlopt_result as int; the C++ exceptions nlopt::roundoff_limited,
/// forced_stop, std::invalid_argument, std::bad_alloc and std::runtime_error are caught and
/// mapped through their codes) to Termination, given whether a feasible evaluation was found:
/// SUCCESS, STOPVAL, FTOL, XTOL → kConverged; MAXEVAL, MAXTIME, FORCED_STOP (the driver stops
/// NLopt at max_evaluations hook calls) → kIterationLimit; those two groups → kInfeasible
/// without a feasible evaluation; ROUNDOFF_LIMITED → kNoProgress; FAILURE, INVALID_ARGS,
/// OUT_OF_MEMORY and unknown codes → kNumericalFailure.
Termination MapNloptResult(int nlopt_result, bool best_feasible);
/// NLopt's name of a result code ("NLOPT_SUCCESS", "NLOPT_ROUNDOFF_LIMITED", ...).
std::string NloptResultName(int nlopt_result);

/// One start (start_index in [0, options.starts)) of the optimizer over the box for one site
/// choice; every evaluation goes through `evaluate`. Deterministic (file comment). A box with
/// no variables evaluates its start once. An exception thrown by `evaluate` stops NLopt and is
/// rethrown, except nlopt::roundoff_limited, which ends the run as NLopt's own outcome
/// (kNoProgress, as when NLopt raises it).
/// @throws primer::Error for invalid options, a malformed box or start_index < 0.
OptimizerRun RunOptimizer(const SearchBox& box, const std::vector<int>& sites,
                          const OptimizerOptions& options, int start_index,
                          const EvaluateFunction& evaluate);

/// The same on a DesignProblem's Box(sites).
OptimizerRun RunOptimizer(const DesignProblem& problem, const std::vector<int>& sites,
                          const OptimizerOptions& options, int start_index,
                          const EvaluateFunction& evaluate);

/// Every start 0..options.starts-1 in turn; the hook gets a run-local index per start.
std::vector<OptimizerRun> RunMultiStart(const DesignProblem& problem,
                                        const std::vector<int>& sites,
                                        const OptimizerOptions& options,
                                        const EvaluateFunction& evaluate);

/// The start point of start s (file units): the box's start for s = 0, else a seeded draw.
VectorX StartPoint(const SearchBox& box, long long seed, int start_index);

/// A non-dominated set over (objective W, ParetoFigures): minimize W, maximize authority,
/// minimize peak force, minimize gait deviation. Only feasible evaluations enter. Entries in a
/// deterministic order: by W, then id. An entry equal in every figure to an existing one does
/// not enter (the earlier id is kept).
class ParetoArchive {
 public:
  struct Entry {
    long long id = -1;  ///< the caller's identifier (e.g. the study's evaluation number)
    Evaluation evaluation;
  };
  /// Offers an evaluation; true if it entered (and removed the entries it dominates).
  bool Insert(long long id, const Evaluation& evaluation);
  const std::vector<Entry>& entries() const { return entries_; }
  /// True if a dominates b (no worse in every figure, better in one).
  static bool Dominates(const Evaluation& a, const Evaluation& b);

 private:
  std::vector<Entry> entries_;
};

}  // namespace primer::design
