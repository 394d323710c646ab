#pragma once

/// @file
/// Unsteady circulatory lift: Prandtl lifting line with the Wagner indicial function — the
/// seed paper's Σ_Aero (arXiv 2207.12353, its Eq. 1 state-space form), following Boutet &
/// Dimitriadis, "Unsteady lifting line theory using the Wagner function for the aerodynamic and
/// aeroelastic modeling of 3D wings", Aerospace 5(3):92, 2018. Written here in a dimensionally
/// consistent form derived from indicial-function theory; every quantity carries SI units.
///
/// ## Notation (all per lifting-line station j = 0..N-1, mode n = 1..N)
/// - b (m): full tip-to-tip span; y = (b/2) cos θ (m), θ ∈ (0, π); station j at θ_j.
/// - c_j (m) chord, b_j = c_j/2 (m) semichord, w_j (m) effective strip width (lift per strip
///   = lift per unit span × w_j), U_j (m/s) speed of the relative flow in the chord plane.
/// - a0 (1/rad): 2-D lift slope, 2π by default.
/// - q_j (m²/s): quasi-steady 2-D circulation demand, the circulation the section would carry
///   in steady 2-D flow at its kinematic angle of attack: q_j = ½ c_j U_j C_l,j (e.g.
///   C_l = a0 α_j). This is the model input y1.
///
/// ## Equations
/// (1) Circulation series: Γ(θ, t) = Σ_n G_n(t) sin(nθ) (m²/s). G_n (m²/s) relates to the
///     seed's dimensionless a_n by G_n = ½ a0 c0 U a_n for a reference speed U and root chord
///     c0 (DimensionlessModeAmplitudes()).
/// (2) Induced downwash (Prandtl), positive down:
///     w(θ) = (1/4π) ∫ (dΓ/dy')/(y - y') dy' = Σ_n n G_n sin(nθ) / (2 b sin θ)   (m/s).
/// (3) Effective circulation demand: the section sees α - w/U, so its demand drops by
///     ½ a0 c_j U_j (w_j/U_j) = ½ a0 c_j w_j — the speed cancels:
///     e_j = q_j - (K G)_j,   K_jn = a0 c_j n sin(nθ_j) / (4 b sin θ_j)   (dimensionless).
/// (4) Wagner function, R.T. Jones form, s = ∫ U_j dt / b_j (semichords travelled):
///     Φ(s) = 1 - A1 e^(-ε1 s) - A2 e^(-ε2 s), A1 = 0.165, ε1 = 0.0455, A2 = 0.335, ε2 = 0.3;
///     ψ0 = Φ(0) = 1 - A1 - A2 = 0.5.
/// (5) Duhamel's integral Γ_j = ψ0 e_j(t) + ∫ e_j(τ) dΦ/dτ (t - τ) dτ realized by two lag
///     states per station (m²/s) with time constants b_j / (ε_i U_j) (s):
///     ġ_ij = (ε_i U_j / b_j) (e_j - g_ij),   Γ_j = ψ0 e_j + A1 g_1j + A2 g_2j.
///     For a step e_j = E at constant U_j from g = 0: g_ij = E (1 - e^(-ε_i s)), so
///     Γ_j = E Φ(s) exactly. For time-varying U_j this is the usual generalization (s
///     accumulates ∫U dt/b); U_j = 0 freezes the memory (no division by U).
/// (6) Lifting line, collocated at the N stations: Σ_n G_n sin(nθ_j) = Γ_j. With
///     S_jn = sin(nθ_j) and (3), (5):  M G = ψ0 q + A1 g_1 + A2 g_2,  M = S + ψ0 K.
///     M depends on the planform only (not on U), so it is factored once: P = M⁻¹.
/// (7) Mode-amplitude state: G = ψ0 P q + G̃ with G̃ = P (A1 g_1 + A2 g_2) (m²/s), the part
///     of the mode amplitudes carried by the wake's memory. Differentiating,
///     dG̃/dt = P (A1 ġ_1 + A2 ġ_2). The state is ξ = [G̃; g_1; g_2] (size 3N: per station the
///     mode amplitude it carries and its two Wagner lag states, 48 for the Aerobat's 16
///     strips). The feedthrough ψ0 P q stays in D, so no input rate dq/dt is needed.
///     G̃ - P (A1 g_1 + A2 g_2) = 0 is a linear invariant with constant coefficients: ξ = 0
///     satisfies it and RK4 (any Runge-Kutta method) preserves it to round-off. It is also
///     why A(t) has N zero eigenvalues: the minimal order is 2N; the 3N form is the seed's.
/// (8) State space (seed Eq. 1), Λ_i = diag(ε_i U_j / b_j) (1/s), y1 = q, y2 = L (N):
///     ξ̇ = A(t) ξ + B(t) y1,  y2 = C(t) ξ + D(t) y1 with, writing R = I - ψ0 K P,
///       A = [ -P(A1Λ1 + A2Λ2)K   -A1 P Λ1   -A2 P Λ2 ]     B = [ P(A1Λ1 + A2Λ2) R ]
///           [ -Λ1 K              -Λ1         0       ]         [ Λ1 R             ]
///           [ -Λ2 K               0         -Λ2      ]         [ Λ2 R             ]
///       C = ρ diag(U_j w_j) [ S  0  0 ],   D = ψ0 ρ diag(U_j w_j) S P.
///     (StateSpaceMatrices() forms them; EvaluateUnsteadyLift() evaluates the same equations
///     without forming them.)
/// (9) Circulatory lift per strip (Kutta-Joukowski): L_j = ρ U_j Γ_j w_j (N), Γ_j = (S G)_j.
///     Its direction (⟂ relative flow) and the quasi-steady drag are added by the caller
///     (aero_model.h).
/// (10) Steady state (ġ = 0): g_i = e, so (S + K) G = q, Prandtl's monoplane equation. For an
///     elliptic chord c = c_r sin θ with linear demand q = ½ a0 c U α this gives G = G_1 sin θ
///     and C_Lα = a0 / (1 + a0/(π AR)), AR = b²/area.
/// (11) Wake (the seed's Fig. 6): shed vorticity ∝ -∂Γ/∂t = -Σ_n Ġ_n sin(nθ), with
///     Ġ = dG̃/dt + ψ0 P dq/dt (m²/s²); trailing vorticity ∝ ∂Γ/∂y =
///     -Σ_n n G_n cos(nθ) / ((b/2) sin θ) (m/s).
///
/// Not modelled (as in the seed's Σ_Aero): non-circulatory (added-mass) lift, unsteady drag.

#include <cmath>
#include <string>
#include <type_traits>
#include <vector>

#include <Eigen/Core>

#include "aero/aero_code.h"
#include "common/eigen_types.h"
#include "common/error.h"
#include "common/fields.h"
#include "common/units.h"

namespace primer::aero {

/// Dynamic column vector of scalar T.
template <typename T>
using VectorXT = Eigen::Matrix<T, Eigen::Dynamic, 1>;

/// R.T. Jones's two-exponential approximation of the Wagner function,
/// Φ(s) = 1 - a1 e^(-eps1 s) - a2 e^(-eps2 s), s in semichords travelled.
struct WagnerCoefficients {
  double a1 = 0.165;    ///< amplitude of the slow term (dimensionless), >= 0
  double eps1 = 0.0455;  ///< rate of the slow term (1/semichord), > 0
  double a2 = 0.335;    ///< amplitude of the fast term (dimensionless), >= 0
  double eps2 = 0.3;    ///< rate of the fast term (1/semichord), > 0
  /// Φ(0) = 1 - a1 - a2: the immediate fraction of a step's circulation.
  double psi0() const { return 1.0 - a1 - a2; }
  /// Φ(s) (dimensionless) at s semichords.
  double Phi(double s) const;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("a1", &a1).NonNegative().Doc("amplitude of the slow term"));
    a->Visit(Field("eps1", &eps1).Positive().Unit("1/semichord"));
    a->Visit(Field("a2", &a2).NonNegative().Doc("amplitude of the fast term"));
    a->Visit(Field("eps2", &eps2).Positive().Unit("1/semichord"));
  }
};

/// Where the lifting-line stations are and what they carry. One station per strip.
struct LiftingLineGeometry {
  /// Full tip-to-tip span b (m), > 0.
  double span_m = 0.0;
  /// Spanwise coordinate y_j (m) of each station, |y_j| < span/2, all distinct. Size N >= 1.
  std::vector<double> station_y_m;
  /// Chord c_j (m) at each station, > 0; size N.
  std::vector<double> chord_m;
  /// Effective width w_j (m) of each station's strip, > 0; size N. Lift per strip =
  /// ρ U_j Γ_j w_j.
  std::vector<double> width_m;

  /// True if usable; otherwise false and, if `why` is not null, a message naming the field,
  /// its value and the rule.
  bool IsValid(std::string* why) const;
};

/// Options of the unsteady lift model.
struct UnsteadyLiftOptions {
  /// 2-D lift slope a0 (1/rad), > 0. Thin-airfoil theory: 2π.
  double lift_slope_per_rad = 2.0 * kPi;
  /// Air density ρ (kg/m³), > 0. 1.225 (sea level) by default; the group's code uses 1.0.
  double air_density_kgpm3 = 1.225;
  /// Root chord c0 (m), > 0; only scales the dimensionless mode amplitudes a_n reported by
  /// DimensionlessModeAmplitudes(). 0.16 m for the Aerobat.
  double root_chord_m = 0.16;
  /// The Wagner approximation; R.T. Jones by default.
  WagnerCoefficients wagner;

  /// True if usable; otherwise false and "UnsteadyLiftOptions: field '<field>': <problem>".
  bool IsValid(std::string* why) const;

  template <typename Archive>
  void Serialize(Archive* a) {
    a->Visit(Field("lift_slope_per_rad", &lift_slope_per_rad).Positive().Unit("1/rad"));
    a->Visit(Field("air_density_kgpm3", &air_density_kgpm3).Positive().Unit("kg/m^3"));
    a->Visit(Field("root_chord_m", &root_chord_m).Positive().Unit("m"));
    a->Visit(Field("wagner", &wagner));
  }
};

/// Immutable unsteady lifting-line model: the geometry-dependent matrices of the file
/// comment, formed and factored once. Sizes: N stations = N modes, 3N states.
class UnsteadyLiftModel {
 public:
  /// @throws primer::Error if geometry or options are invalid (message names the field), or
  ///   if the stations make the collocation matrix M = S + ψ0 K singular.
  UnsteadyLiftModel(const LiftingLineGeometry& geometry, const UnsteadyLiftOptions& options);

  /// N: stations, modes and strips.
  int num_stations() const { return num_stations_; }
  /// 3N: [G̃ (N); g_1 (N); g_2 (N)].
  int num_states() const { return 3 * num_stations_; }

  /// The geometry the model was built from (a copy).
  const LiftingLineGeometry& geometry() const { return geometry_; }
  /// The options the model was built from (a copy).
  const UnsteadyLiftOptions& options() const { return options_; }
  /// θ_j (rad), size N.
  const VectorX& theta() const { return theta_; }
  /// Semichord b_j = c_j/2 (m), size N.
  const VectorX& semichord() const { return semichord_; }
  /// S_jn = sin(n θ_j), N × N (row: station, column: mode n = column + 1).
  const MatrixX& sine() const { return sine_; }
  /// K of Eq. (3), N × N, dimensionless.
  const MatrixX& induction() const { return induction_; }
  /// P = (S + ψ0 K)⁻¹, N × N.
  const MatrixX& collocation_inverse() const { return collocation_inverse_; }
  /// K P, N × N.
  const MatrixX& induction_times_inverse() const { return induction_times_inverse_; }

 private:
  LiftingLineGeometry geometry_;
  UnsteadyLiftOptions options_;
  int num_stations_ = 0;
  VectorX theta_, semichord_;
  MatrixX sine_, induction_, collocation_inverse_, induction_times_inverse_;
};

/// Scratch and results of EvaluateUnsteadyLift, sized once from the model (N = stations).
template <typename T>
struct UnsteadyLiftWorkspace {
  /// Sizes every member from `model`; the workspace must be used with that model only.
  explicit UnsteadyLiftWorkspace(const UnsteadyLiftModel& model)
      : modes(model.num_stations()),
        effective_demand(model.num_stations()),
        circulation(model.num_stations()),
        lift(model.num_stations()),
        mode_rate(model.num_stations()),
        shed_rate(model.num_stations()),
        trailing(model.num_stations()),
        scratch(model.num_stations()) {}

  /// Results of EvaluateUnsteadyLift:
  VectorXT<T> modes;             ///< G_n (m²/s), mode amplitudes, size N.
  VectorXT<T> effective_demand;  ///< e_j (m²/s), demand after induced downwash, size N.
  VectorXT<T> circulation;       ///< Γ_j (m²/s) at the stations, size N.
  VectorXT<T> lift;              ///< L_j = ρ U_j Γ_j w_j (N), circulatory lift per strip.
  /// Results of EvaluateWake:
  VectorXT<T> mode_rate;  ///< dG_n/dt (m²/s²), size N.
  VectorXT<T> shed_rate;  ///< -∂Γ/∂t at the stations (m²/s²) ∝ shed vorticity, size N.
  VectorXT<T> trailing;   ///< ∂Γ/∂y at the stations (m/s) ∝ trailing vorticity, size N.
  /// Internal scratch, size N.
  VectorXT<T> scratch;
};

namespace internal {

// The same for run-time sizes; the restrict qualifiers let GCC vectorize over the rows.
inline void MatVecDynamic(const double* __restrict a, Eigen::Index rows, Eigen::Index cols,
                          const double* __restrict x, double* __restrict y) {
  for (Eigen::Index i = 0; i < rows; ++i) y[i] = a[i] * x[0];
  for (Eigen::Index k = 1; k < cols; ++k) {
    const double xk = x[k];
    const double* column = a + k * rows;
    for (Eigen::Index i = 0; i < rows; ++i) y[i] += column[i] * xk;
  }
}

// y = A x for a double matrix and a T vector, without allocating. Every T sums row i in the
// same order (k = 0, 1, ..., cols-1; no Eigen product, whose reduction order is its own), so
// the double and Jet paths agree bit for bit. For double, the Aerobat's 16 stations take the
// kernel of the process's instruction set (aero_code.h; the same bits whichever). For a Jet, a
// row's sum is accumulated in a local (value and derivative in registers) rather than in y.
// x and y must not alias.
template <typename T, typename In, typename Out>
void MatVec(const MatrixX& a, const In& x, Out&& y) {
  const Eigen::Index rows = a.rows(), cols = a.cols();
  PRIMER_ASSERT(x.size() == cols && y.size() == rows);
  if constexpr (std::is_same_v<T, double>) {
    if (rows == 16 && cols == 16) {
      ActiveAeroKernels().matvec16(a.data(), x.data(), y.data());
    } else {
      MatVecDynamic(a.data(), rows, cols, x.data(), y.data());
    }
  } else {
    for (Eigen::Index i = 0; i < rows; ++i) {
      T acc = a(i, 0) * x[0];
      for (Eigen::Index k = 1; k < cols; ++k) acc += a(i, k) * x[k];
      y[i] = acc;
    }
  }
}

}  // namespace internal

/// The hot evaluation: state derivative (Eq. 7-8) and circulatory lift (Eq. 9).
/// state: ξ = [G̃; g_1; g_2], size 3N (m²/s). demand: q, size N (m²/s). speed: U, size N
/// (m/s, >= 0). state_dot: ξ̇, size 3N (m²/s²), must not alias state. Results also in
/// ws->modes, ws->effective_demand, ws->circulation, ws->lift. Never allocates.
/// Precondition (PRIMER_ASSERT): sizes as stated; ws built from `model`.
template <typename T>
void EvaluateUnsteadyLift(const UnsteadyLiftModel& model,
                          const Eigen::Ref<const VectorXT<T>>& state,
                          const Eigen::Ref<const VectorXT<T>>& demand,
                          const Eigen::Ref<const VectorXT<T>>& speed,
                          UnsteadyLiftWorkspace<T>* ws, Eigen::Ref<VectorXT<T>> state_dot) {
  const int n = model.num_stations();
  const WagnerCoefficients& wagner = model.options().wagner;
  const double psi0 = wagner.psi0();
  const double rho = model.options().air_density_kgpm3;
  PRIMER_ASSERT(state.size() == 3 * n && state_dot.size() == 3 * n);
  PRIMER_ASSERT(demand.size() == n && speed.size() == n && ws->modes.size() == n);
  // (7) G = ψ0 P q + G̃ (G̃ = state[0, n)).
  internal::MatVec<T>(model.collocation_inverse(), demand, ws->modes);
  for (int j = 0; j < n; ++j) ws->modes[j] = psi0 * ws->modes[j] + state[j];
  // (3) e = q - K G.
  internal::MatVec<T>(model.induction(), ws->modes, ws->effective_demand);
  for (int j = 0; j < n; ++j) ws->effective_demand[j] = demand[j] - ws->effective_demand[j];
  // (5) lag states g1 = state[n, 2n), g2 = state[2n, 3n); scratch = A1 ġ1 + A2 ġ2.
  for (int j = 0; j < n; ++j) {
    const T rate = speed[j] * (1.0 / model.semichord()[j]);  // U_j / b_j (1/s)
    const T g1_dot = (wagner.eps1 * rate) * (ws->effective_demand[j] - state[n + j]);
    const T g2_dot = (wagner.eps2 * rate) * (ws->effective_demand[j] - state[2 * n + j]);
    state_dot[n + j] = g1_dot;
    state_dot[2 * n + j] = g2_dot;
    ws->scratch[j] = wagner.a1 * g1_dot + wagner.a2 * g2_dot;
  }
  // (7) dG̃/dt = P (A1 ġ1 + A2 ġ2).
  internal::MatVec<T>(model.collocation_inverse(), ws->scratch, state_dot.head(n));
  // (6), (9) Γ = S G, L = ρ U Γ w.
  internal::MatVec<T>(model.sine(), ws->modes, ws->circulation);
  for (int j = 0; j < n; ++j) {
    ws->lift[j] = (rho * model.geometry().width_m[j]) * speed[j] * ws->circulation[j];
  }
}

/// Wake quantities of Eq. (11) at the stations, after EvaluateUnsteadyLift on the same ws.
/// state_dot: ξ̇ from that call, size 3N. demand_rate: dq/dt, size N (m²/s²) — the caller
/// supplies it (e.g. by differencing the demand between steps); it only affects the shed
/// vorticity, not the dynamics. Fills ws->mode_rate, ws->shed_rate, ws->trailing. Not
/// allocating, but not needed by the dynamics.
template <typename T>
void EvaluateWake(const UnsteadyLiftModel& model, const Eigen::Ref<const VectorXT<T>>& state_dot,
                  const Eigen::Ref<const VectorXT<T>>& demand_rate,
                  UnsteadyLiftWorkspace<T>* ws) {
  const int n = model.num_stations();
  const double psi0 = model.options().wagner.psi0();
  const double half_span = 0.5 * model.geometry().span_m;
  internal::MatVec<T>(model.collocation_inverse(), demand_rate, ws->mode_rate);
  for (int j = 0; j < n; ++j) ws->mode_rate[j] = psi0 * ws->mode_rate[j] + state_dot[j];
  internal::MatVec<T>(model.sine(), ws->mode_rate, ws->shed_rate);
  for (int j = 0; j < n; ++j) {
    ws->shed_rate[j] = -ws->shed_rate[j];
    const double theta = model.theta()[j];
    T sum(0.0);
    for (int m = 1; m <= n; ++m) sum += (m * std::cos(m * theta)) * ws->modes[m - 1];
    ws->trailing[j] = sum * (-1.0 / (half_span * std::sin(theta)));
  }
}

/// The matrices of Eq. (8) at station speeds `speed` (m/s, size N).
struct StateSpace {
  MatrixX a;  ///< 3N × 3N (1/s)
  MatrixX b;  ///< 3N × N (1/s)
  MatrixX c;  ///< N × 3N (kg/m² · m/s · m: N per m²/s)
  MatrixX d;  ///< N × N (N per m²/s)
};

/// Forms A(t), B(t), C(t), D(t) of Eq. (8) for the given speeds. Allocates (analysis only).
/// @throws primer::Error if speed has the wrong size or a negative/non-finite entry.
StateSpace StateSpaceMatrices(const UnsteadyLiftModel& model,
                              const Eigen::Ref<const VectorX>& speed);

/// Steady mode amplitudes G (m²/s, size N) for demand q (size N): (S + K) G = q, Eq. (10).
/// @throws primer::Error if demand has the wrong size.
VectorX SteadyModes(const UnsteadyLiftModel& model, const Eigen::Ref<const VectorX>& demand);

/// The state ξ that is steady for demand q at any positive speeds: G̃ = G - ψ0 P q,
/// g_1 = g_2 = q - K G with G = SteadyModes(q). Size 3N.
/// @throws primer::Error if demand has the wrong size.
VectorX SteadyState(const UnsteadyLiftModel& model, const Eigen::Ref<const VectorX>& demand);

/// Γ(y) (m²/s) and ∂Γ/∂y (m/s) of Eq. (1) and (11) at spanwise y (m), |y| < span/2, for mode
/// amplitudes G (size N).
/// @throws primer::Error if |y| >= span/2 or G has the wrong size.
void EvaluateCirculation(const UnsteadyLiftModel& model, const Eigen::Ref<const VectorX>& modes,
                         double y_m, double* circulation, double* circulation_dy);

/// The seed's dimensionless a_n = G_n / (½ a0 c0 U_ref) for reference speed U_ref (m/s, > 0).
/// @throws primer::Error if U_ref <= 0 or modes has the wrong size.
VectorX DimensionlessModeAmplitudes(const UnsteadyLiftModel& model,
                                    const Eigen::Ref<const VectorX>& modes,
                                    double reference_speed_mps);

}  // namespace primer::aero
