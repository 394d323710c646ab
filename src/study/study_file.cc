#include "study/study_file.h"

#include <filesystem>
#include <set>
#include <sstream>

#include "common/error.h"
#include "common/yaml_reader.h"

namespace primer::study {
namespace fs = std::filesystem;

namespace {

// A cross-field problem: the field's path (as in the file) and what is wrong.
struct Problem {
  std::vector<std::string> path;  // keys / list indices as text
  std::string message;
};

std::string PathText(const std::vector<std::string>& path) {
  std::string text;
  for (const std::string& p : path) {
    if (!p.empty() && p[0] == '[') {
      text += p;
    } else {
      text += (text.empty() ? "" : ".") + p;
    }
  }
  return text;
}

std::optional<Problem> CrossFieldProblem(const StudySpec& s) {
  auto bad_name = [](const std::string& name) {
    if (name.empty()) return true;
    for (char c : name) {
      if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '-')) return true;
    }
    return false;
  };
  if (bad_name(s.name)) {
    return Problem{{"name"}, "= '" + s.name + "', must be letters, digits, '_' and '-' only "
                             "(it names the output directory reports/<name>/)"};
  }
  const DesignSpaceSpec& d = s.design_space;
  if (d.candidate_sites.empty()) {
    return Problem{{"design_space", "candidate_sites"}, "is empty, must name at least one site"};
  }
  std::set<std::string> seen;
  for (std::size_t i = 0; i < d.candidate_sites.size(); ++i) {
    if (!seen.insert(d.candidate_sites[i]).second) {
      return Problem{{"design_space", "candidate_sites", "[" + std::to_string(i) + "]"},
                     "= '" + d.candidate_sites[i] + "' is listed twice"};
    }
  }
  if (d.sites_per_wing > static_cast<int>(d.candidate_sites.size())) {
    return Problem{{"design_space", "sites_per_wing"},
                   "= " + std::to_string(d.sites_per_wing) + ", must be <= the number of "
                   "candidate sites (" + std::to_string(d.candidate_sites.size()) + ")"};
  }
  {
    // The number of tasks, before anything enumerates them: C(m, k) site choices (squared when
    // the wings are independent) times the starts.
    double choices = 1;
    const int m = static_cast<int>(d.candidate_sites.size());
    for (int i = 0; i < d.sites_per_wing; ++i) choices = choices * (m - i) / (i + 1);
    if (!d.mirrored) choices *= choices;
    const double tasks = choices * s.optimizer.starts;
    if (tasks > kMaxStudyTasks) {
      std::ostringstream m_text;
      m_text << "= " << d.sites_per_wing << " gives " << tasks << " tasks (site choices x "
             << "optimizer.starts), more than " << kMaxStudyTasks << "; choose fewer sites";
      return Problem{{"design_space", "sites_per_wing"}, m_text.str()};
    }
  }
  std::set<std::string> names;
  for (std::size_t i = 0; i < d.geometry.size(); ++i) {
    const GeometryVariableSpec& g = d.geometry[i];
    const std::string index = "[" + std::to_string(i) + "]";
    if (!(g.lower < g.upper)) {
      std::ostringstream m;
      m << "= " << g.upper << ", must be > lower (" << g.lower << ")";
      return Problem{{"design_space", "geometry", index, "upper"}, m.str()};
    }
    if (!names.insert(g.name).second) {
      return Problem{{"design_space", "geometry", index, "name"},
                     "= '" + g.name + "' is listed twice"};
    }
    if (seen.count(g.name) != 0) {
      return Problem{{"design_space", "geometry", index, "name"},
                     "= '" + g.name + "' is also a candidate site; a parameter is either "
                     "varied by the optimizer or driven by a primer"};
    }
  }
  std::set<std::string> scenario_names;
  for (std::size_t i = 0; i < s.validation.scenarios.size(); ++i) {
    const ScenarioSpec& sc = s.validation.scenarios[i];
    const std::string index = "[" + std::to_string(i) + "]";
    if (!scenario_names.insert(sc.name).second) {
      return Problem{{"validation", "scenarios", index, "name"},
                     "= '" + sc.name + "' is listed twice"};
    }
    if (sc.trim && sc.stand != "free") {
      return Problem{{"validation", "scenarios", index, "trim"},
                     "= true needs stand: free (a roll gimbal starts from the plant's initial "
                     "condition)"};
    }
  }
  if (s.validation.top_k > 0 && s.validation.scenarios.empty()) {
    return Problem{{"validation", "scenarios"}, "is empty, but top_k > 0 finalists are to fly"};
  }
  return std::nullopt;
}

// The node at `path` in the file (as deep as it exists), for a line number.
YAML::Node NodeAt(const YAML::Node& root, const std::vector<std::string>& path) {
  YAML::Node node = root;
  for (const std::string& p : path) {
    YAML::Node next;
    if (!p.empty() && p[0] == '[' && node.IsSequence()) {
      const std::size_t i = std::stoul(p.substr(1));
      if (i >= node.size()) break;
      next = node[i];
    } else if (node.IsMap() && node[p]) {
      next = node[p];
    } else {
      break;
    }
    node = next;
  }
  return node;
}

std::string Resolve(const std::string& value, std::string_view file_name, bool builtin_ok) {
  if (value.empty()) return value;
  const fs::path path(value);
  if (path.is_absolute()) return value;
  const fs::path beside = fs::path(file_name).parent_path() / path;
  std::error_code ec;
  if (fs::exists(beside, ec)) return beside.string();
  // A built-in name (no '/' and no extension) stays as it is.
  if (builtin_ok && value.find('/') == std::string::npos && path.extension().empty()) {
    return value;
  }
  return beside.string();
}

}  // namespace

bool StudySpec::IsValid(std::string* why) const {
  if (!CheckFields(*this, why)) return false;
  const std::optional<Problem> p = CrossFieldProblem(*this);
  if (!p) return true;
  if (why != nullptr) *why = "field '" + PathText(p->path) + "' " + p->message;
  return false;
}

StudyFile ParseStudy(std::string_view yaml_text, std::string_view file_name) {
  const YAML::Node root = ParseYaml(yaml_text, file_name);
  StudyFile study;
  study.file = std::string(file_name);
  ReadFields(root, file_name, "", &study.spec);
  if (const std::optional<Problem> p = CrossFieldProblem(study.spec)) {
    FailAt(NodeAt(root, p->path), file_name, PathText(p->path), p->message);
  }
  study.plant_path = Resolve(study.spec.plant, file_name, /*builtin_ok=*/true);
  study.mechanism_path = Resolve(study.spec.mechanism, file_name, /*builtin_ok=*/true);
  return study;
}

StudyFile LoadStudy(std::string_view path) {
  return ParseStudy(ReadTextFile(path, "study file"), path);
}

std::string StudySchemaText() { return FormatFieldList(ListFields<StudySpec>()); }

nlohmann::json StudyToJson(const StudySpec& spec) { return FieldsToJson(spec); }

}  // namespace primer::study
