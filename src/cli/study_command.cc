#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>
#include <optional>
#include <ostream>
#include <sstream>

#include <boost/program_options.hpp>

#include "cli/commands.h"
#include "cli/options.h"
#include "common/error.h"
#include "common/output.h"
#include "report/study_report.h"
#include "study/design_study.h"
#include "study/mpi_transport.h"
#include "study/results_store.h"
#include "study/runner.h"
#include "study/study_file.h"

namespace primer::cli {

namespace po = boost::program_options;

namespace {

constexpr int kMaxJobs = 256;

// A progress line only on a terminal (README: quiet when not a terminal).
bool ProgressWanted(const std::ostream& err) {
  return err.rdbuf() == std::cerr.rdbuf() && ::isatty(STDERR_FILENO) == 1;
}

std::string Duration(double s) {
  if (!(s >= 0)) return "?";
  std::ostringstream o;
  if (s < 90) {
    o << static_cast<int>(std::round(s)) << " s";
  } else {
    o << static_cast<int>(std::round(s / 60)) << " min";
  }
  return o.str();
}

}  // namespace

int RunStudy(const std::vector<std::string>& args, std::ostream& out, std::ostream& err) {
  std::string study_path;
  std::string out_dir;
  int jobs = 1;
  po::options_description options(
      "primer study STUDY.yaml: a design study. Every site choice of the design space times\n"
      "every optimizer start is one deterministic NLopt run over the geometry variables,\n"
      "minimizing the work per correction under the screening constraints; every evaluation\n"
      "is appended to DIR/evaluations.jsonl as it finishes. The top K distinct feasible\n"
      "designs then fly the study's scenarios in closed loop; the best design is the best\n"
      "validated one. Under `mpirun -np N` (a build with MPI) the tasks are spread over the\n"
      "ranks; rank 0 writes every file; the results equal one process's.\n\n"
      "options");
  // clang-format off
  options.add_options()
      ("help,h", "show this help and the study file schema")
      ("out", po::value(&out_dir),
       "study directory (default reports/<study name>/): evaluations.jsonl, best.yaml, "
       "best_plant.yaml, summary.json, report.html")
      ("jobs", po::value(&jobs)->default_value(1),
       "worker threads (1..256): tasks in parallel, the same results as --jobs 1")
      ("resume",
       "continue the unfinished study in --out: recorded evaluations are served, not "
       "repeated; the results equal an uninterrupted run's");
  // clang-format on
  po::options_description hidden;
  hidden.add_options()("study", po::value(&study_path));
  po::options_description all;
  all.add(options).add(hidden);
  po::positional_options_description positional;
  positional.add("study", 1);
  po::variables_map vm;
  po::store(ParseCommandLine(args, all, positional), vm);
  if (vm.count("help")) {
    out << "usage: primer study STUDY.yaml [--out DIR] [--jobs N] [--resume]\n\n"
        << options << "\nStudy file schema (YAML; every key but name and "
                      "design_space.candidate_sites is optional):\n"
        << study::StudySchemaText()
        << "\nOutputs in DIR:\n"
           "  evaluations.jsonl  one JSON line per evaluation (kind screening / validation /\n"
           "                     reference, task, index, seed, status, reason, design, result)\n"
           "  best.yaml          the best design as a mechanism file with its primer sites\n"
           "                     (primer gait --mechanism, primer sensitivity --mechanism)\n"
           "  best_plant.yaml    the study's plant with that mechanism and sites\n"
           "                     (primer simulate --plant, primer sensitivity --plant)\n"
           "  summary.json       counts, finalists, best vs nominal and paper's sites, Pareto\n"
           "  report.html        the report (primer report DIR rebuilds it from these files)\n"
           "A fresh run refuses a directory holding an unfinished study (use --resume) or\n"
           "files primer study did not write; a finished study there is replaced.\n"
           "Exit codes: 0 a best design validated; 2 bad input (file, line and key); 1 no\n"
           "design passed validation (the outputs are still written).\n";
    return kExitSuccess;
  }
  po::notify(vm);
  PRIMER_THROW_UNLESS(!study_path.empty(), "primer study needs a study file (STUDY.yaml)");
  PRIMER_THROW_UNLESS(jobs >= 1 && jobs <= kMaxJobs, "--jobs = ", jobs, ", must be in [1, ",
                      kMaxJobs, "]");
  const bool resume = vm.count("resume") != 0;

  // Everything about the study is checked before any work (exit 2).
  const study::StudyFile file = study::LoadStudy(study_path);
  study::DesignStudy design_study(file);
  if (out_dir.empty()) out_dir = "reports/" + file.spec.name;

  std::unique_ptr<study::Transport> transport = study::MakeMpiTransport();
  const int rank = transport ? transport->rank() : 0;
  std::optional<study::ResultsStore> store;
  if (rank == 0) {
    std::string problem;
    try {
      OutputPlan plan;
      for (const std::string& input : design_study.InputFiles()) plan.AddInput(input);
      store.emplace(out_dir, resume ? study::OpenMode::kResume : study::OpenMode::kFresh,
                    study::StudyToJson(file.spec), &plan);
    } catch (const Error& e) {
      problem = e.what();
    }
    // The other ranks learn whether the store opened (they would wait for rank 0 forever).
    if (transport && transport->size() > 1) transport->Broadcast(problem);
    PRIMER_THROW_UNLESS(problem.empty(), problem);
    if (store->dropped_torn_line()) {
      err << "study: dropped the torn last line of " << store->PathOf("evaluations.jsonl")
          << " (a run killed mid-write); that evaluation is computed again\n";
    }
    if (resume && store->resumed()) {
      err << "study: resuming " << store->directory() << " with " << store->loaded().size()
          << " recorded evaluations\n";
    }
  } else {
    const std::string problem = transport->Broadcast("");
    if (!problem.empty()) return kExitBadInput;  // rank 0 reports it
  }

  study::RunnerOptions runner_options;
  runner_options.jobs = jobs;
  runner_options.top_k = file.spec.validation.top_k;
  runner_options.evaluations_per_task = file.spec.optimizer.max_evaluations;
  // One finalist per primer-site choice: the finalists compare placements.
  runner_options.finalist_group = [](const study::EvaluationRecord& r) {
    return r.design.value("sites", nlohmann::json::array()).dump();
  };
  const bool progress = rank == 0 && ProgressWanted(err);
  if (progress) {
    runner_options.on_progress = [&err](const study::Progress& p) {
      std::ostringstream line;
      line << "\rstudy: " << p.evaluations_done << "/" << p.evaluations_total
           << " evaluations (at most)";
      if (p.validations_total > 0) {
        line << ", " << p.validations_done << "/" << p.validations_total << " validations";
      }
      if (p.has_best) line << ", best W " << p.best_objective << " J";
      line << ", " << Duration(p.elapsed_s) << " elapsed";
      if (p.remaining_s >= 0) line << ", about " << Duration(p.remaining_s) << " left";
      line << "   ";
      err << line.str() << std::flush;
    };
  }
  study::StudyRunner runner(store ? &*store : nullptr, runner_options, transport.get());
  const study::RunnerSummary summary = runner.Run(
      design_study.Tasks(), design_study.MakeTaskFunction(), design_study.MakeValidationFunction());
  if (summary.worker) return kExitSuccess;
  const std::vector<study::EvaluationRecord> reference = design_study.RunReference(&runner);
  if (progress) err << "\n";

  const nlohmann::json summary_json = design_study.Summary(summary, reference);
  if (summary.best >= 0) {
    const design::Candidate best =
        study::CandidateFromJson(summary.validations[summary.best].design);
    store->WriteOutput("best.yaml", design_study.MechanismFileText(best));
    store->WriteOutput("best_plant.yaml", design_study.PlantFileText(best, "best.yaml"));
  }
  store->WriteOutput("summary.json", summary_json.dump(1) + "\n");
  store->WriteOutput("report.html",
                     report::RenderStudyReport(summary_json, study::ReadLog(store->directory()),
                                               store->directory()));
  store->MarkComplete();

  out << report::StudyBriefReport(summary_json) << "wrote " << store->directory() << "/\n";
  return summary.best >= 0 ? kExitSuccess : kExitFailedRun;
}

}  // namespace primer::cli
