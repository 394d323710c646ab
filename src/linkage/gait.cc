#include "linkage/gait.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <sstream>

#include "common/error.h"
#include "common/units.h"

namespace primer::linkage {

bool GaitOptions::IsValid(std::string* why) const {
  std::string problem;
  if (CheckFields(*this, &problem)) return true;
  if (why != nullptr) *why = "GaitOptions: " + problem;
  return false;
}

GaitSummary ComputeGait(const Linkage& linkage, const Eigen::Ref<const VectorX>& p,
                        const GaitOptions& options, LinkageWorkspace* workspace, Gait* gait) {
  PRIMER_DEMAND(workspace != nullptr && gait != nullptr);
  std::string why;
  PRIMER_THROW_UNLESS(options.IsValid(&why), why);
  PRIMER_THROW_UNLESS(p.size() == linkage.num_parameters(), "ComputeGait: p has size ",
                      p.size(), ", expected ", linkage.num_parameters());
  const auto start = std::chrono::steady_clock::now();
  const int n = options.num_samples;
  const int na = linkage.num_angles();
  const int np = linkage.num_parameters();
  const int nd = linkage.num_dyads();
  gait->crank_angle.resize(n);
  gait->angle.resize(n, na);
  gait->rate.resize(n, na);
  gait->acceleration.resize(n, na);
  if (options.parameter_derivatives) {
    gait->d_angle.resize(static_cast<Eigen::Index>(n) * na, np);
    gait->d_rate.resize(static_cast<Eigen::Index>(n) * na, np);
  } else {
    gait->d_angle.resize(0, np);
    gait->d_rate.resize(0, np);
  }
  gait->transmission_deg.resize(n, nd);
  gait->residual_m.resize(n);

  GaitSummary summary;
  summary.num_samples_requested = n;
  summary.num_samples_solved = 0;
  summary.max_loop_residual_m = 0.0;
  summary.max_step_change_rad = 0.0;
  summary.dyads.resize(nd);
  for (int d = 0; d < nd; ++d) summary.dyads[d].dyad = linkage.dyad_name(d);

  const double step = 2.0 * kPi / n;
  summary.termination = Termination::kConverged;
  for (int i = 0; i < n; ++i) {
    const double phi = options.start_crank_angle + step * i;
    // Derivative rows go straight into the gait's rows, except at the last sample, whose rows
    // the workspace keeps too (as after any Solve) and are copied below.
    const Eigen::Index row = static_cast<Eigen::Index>(i) * na;
    const bool direct = options.parameter_derivatives && i + 1 < n;
    const Termination t = internal::SolveInto(
        linkage, p, phi, options.crank_rate, options.crank_acceleration,
        options.parameter_derivatives, workspace, direct ? gait->d_angle.row(row).data() : nullptr,
        direct ? gait->d_rate.row(row).data() : nullptr);
    if (t != Termination::kConverged) {
      summary.termination = t;
      summary.failed_sample = i;
      summary.failed_crank_deg = RadiansToDegrees(phi);
      summary.failed_group = workspace->failed_group() >= 0
                                 ? linkage.groups()[workspace->failed_group()].name
                                 : std::string("loop closure");
      summary.message = workspace->failure();
      break;
    }
    gait->crank_angle[i] = phi;
    for (int a = 0; a < na; ++a) {
      gait->angle(i, a) = workspace->angle(a);
      gait->rate(i, a) = workspace->rate(a);
      gait->acceleration(i, a) = workspace->acceleration(a);
    }
    if (options.parameter_derivatives && !direct) {
      for (int a = 0; a < na; ++a) {
        gait->d_angle.row(row + a) = workspace->d_angle(a);
        gait->d_rate.row(row + a) = workspace->d_rate(a);
      }
    }
    for (int d = 0; d < nd; ++d) {
      const double mu = workspace->transmission_deg(d);
      gait->transmission_deg(i, d) = mu;
      DyadDiagnostics& diag = summary.dyads[d];
      if (diag.min_transmission_deg < 0.0 || mu < diag.min_transmission_deg) {
        diag.min_transmission_deg = mu;
        diag.at_crank_deg = RadiansToDegrees(phi);
      }
    }
    gait->residual_m[i] = workspace->residual_m();
    summary.max_loop_residual_m = std::max(summary.max_loop_residual_m, workspace->residual_m());
    if (i > 0) {
      for (int a = 0; a < linkage.num_links(); ++a) {
        summary.max_step_change_rad = std::max(
            summary.max_step_change_rad, std::abs(gait->angle(i, a) - gait->angle(i - 1, a)));
      }
    }
    summary.num_samples_solved = i + 1;
  }
  for (DyadDiagnostics& diag : summary.dyads) {
    diag.near_singular = diag.min_transmission_deg >= 0.0 &&
                         diag.min_transmission_deg < linkage.options().singularity_warning_deg;
    if (summary.min_transmission_angle_deg < 0.0 ||
        diag.min_transmission_deg < summary.min_transmission_angle_deg) {
      summary.min_transmission_angle_deg = diag.min_transmission_deg;
    }
  }
  summary.solve_time_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  return summary;
}

std::string GaitSummary::BriefReport() const {
  std::ostringstream out;
  out.precision(4);
  out << "gait: " << ToString(termination) << ", " << num_samples_solved << "/"
      << num_samples_requested << " samples";
  if (termination == Termination::kConverged) {
    out << ", max loop residual " << max_loop_residual_m << " m, min transmission angle "
        << min_transmission_angle_deg << " deg";
  } else if (!message.empty()) {
    out << ": " << message;
  }
  return out.str();
}

std::string GaitSummary::FullReport() const {
  std::ostringstream out;
  out.precision(6);
  out << BriefReport() << "\n";
  out << "  solve time " << solve_time_s << " s, largest angle step between samples "
      << max_step_change_rad << " rad\n";
  for (const DyadDiagnostics& d : dyads) {
    out << "  " << d.dyad << ": min transmission angle " << d.min_transmission_deg
        << " deg at crank " << d.at_crank_deg << " deg"
        << (d.near_singular ? "  (near a dead point)" : "") << "\n";
  }
  if (failed_sample >= 0) {
    out << "  failed at sample " << failed_sample << " (crank " << failed_crank_deg
        << " deg) in " << failed_group << "\n";
  }
  return out.str();
}

}  // namespace primer::linkage
