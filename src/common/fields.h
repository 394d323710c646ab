#pragma once

/// @file
/// One field list per Options / Parameters / Summary struct (Drake's `Serialize(Archive*)`
/// idiom). A struct declares its fields once:
///
///     struct OptimizerOptions {
///       std::string algorithm = "LN_COBYLA";
///       int max_evaluations = 200;
///       Mode mode = Mode::kA;
///       SubOptions sub;                     // a struct with its own Serialize
///       std::vector<double> weights;
///       template <typename Archive>
///       void Serialize(Archive* a) {
///         a->Visit(Field("algorithm", &algorithm).OneOf({"LN_COBYLA", "LD_SLSQP"})
///                      .Doc("NLopt algorithm"));
///         a->Visit(Field("max_evaluations", &max_evaluations).AtLeast(1));
///         a->Visit(Field("mode", &mode).Enum({{"a", Mode::kA}, {"b", Mode::kB}}));
///         a->Visit(Field("sub", &sub));
///         a->Visit(Field("weights", &weights).NonNegative());  // the rule holds per element
///       }
///     };
///
/// and one YAML reader (ReadFields), one JSON writer (FieldsToJson), one strict JSON reader
/// (FieldsFromJson), one range check (CheckFields, which an IsValid calls before its
/// cross-field rules) and one schema listing (ListFields, for --help and the README) work from
/// it. Nothing else writes a struct's fields by hand.
///
/// Value types: bool, int, double, std::string, an enum (with .Enum(table)), a struct with
/// Serialize, and std::vector of any of these. Rules: AtLeast (>=), Above (>), AtMost (<=),
/// Below (<), Positive (> 0), NonNegative, InRange (closed; combine Above and Below for open), OneOf (strings), Required (the key must be present when
/// reading), AllowInfinity (doubles are finite otherwise; JSON writes ±infinity as the strings
/// "inf" / "-inf", which both readers accept, as does YAML's ".inf"), AllowNan (NaN means
/// "not set": JSON null, YAML null). A rule on a vector holds
/// for each element. A struct must be default-constructible; Serialize is non-const (the
/// writers and the check const_cast, and do not modify).

#include <charconv>
#include <cmath>
#include <concepts>
#include <initializer_list>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include "common/error.h"
#include "common/yaml_reader.h"

namespace primer {

/// One line of a struct's schema (ListFields).
struct FieldInfo {
  std::string path;          ///< "sub.key"; a vector of structs lists its element as "key[]"
  std::string type;          ///< "number", "integer", "bool", "string", "one of a|b", "list of ..."
  std::string unit;          ///< "" when none was declared
  std::string doc;           ///< "" when none was declared
  std::string default_text;  ///< the default value as text ("" for a struct)
  std::string rule;          ///< e.g. ">= 1", "> 0", "in [0, 1]", "" when none
  bool required = false;
};

template <typename T>
class FieldRef;

namespace internal {

/// An archive that does nothing, used only to detect a Serialize member.
struct ProbeArchive {
  template <typename T>
  void Visit(const FieldRef<T>&) {}
};

template <typename T>
struct IsVector : std::false_type {
  using Element = T;
};
template <typename T, typename A>
struct IsVector<std::vector<T, A>> : std::true_type {
  using Element = T;
};

}  // namespace internal

/// True for a struct that declares its fields (has `template <class A> void Serialize(A*)`).
template <typename T>
concept Serializable = requires(T& t, internal::ProbeArchive* a) { t.Serialize(a); };

/// A scalar a field (or a vector field's element) can hold.
template <typename T>
concept FieldScalar = std::same_as<T, bool> || std::same_as<T, int> ||
                      std::same_as<T, double> || std::same_as<T, std::string> ||
                      std::is_enum_v<T> || Serializable<T>;

/// A field: its name, where its value lives, and its rules. Built by Field(name, &member).
/// T is a FieldScalar or a std::vector of one.
template <typename T>
class FieldRef {
 public:
  using Element = typename internal::IsVector<T>::Element;
  static_assert(FieldScalar<Element>, "a field holds bool, int, double, std::string, an enum, "
                                      "a struct with Serialize, or a std::vector of these");

  FieldRef(std::string_view name, T* value) : name_(name), value_(value) {}

  FieldRef& AtLeast(double lower) { return Lower(lower, false); }
  FieldRef& AtMost(double upper) {
    upper_ = upper;
    return *this;
  }
  FieldRef& Above(double lower) { return Lower(lower, true); }
  FieldRef& Below(double upper) {
    upper_ = upper;
    upper_strict_ = true;
    return *this;
  }
  FieldRef& Positive() { return Lower(0.0, true); }
  FieldRef& NonNegative() { return Lower(0.0, false); }
  FieldRef& InRange(double lower, double upper) {
    Lower(lower, false);
    return AtMost(upper);
  }
  FieldRef& OneOf(std::initializer_list<std::string_view> choices) {
    for (std::string_view c : choices) choices_.emplace_back(c);
    return *this;
  }
  FieldRef& Enum(std::initializer_list<std::pair<std::string_view, Element>> table) {
    for (const auto& [text, value] : table) enum_table_.emplace_back(std::string(text), value);
    return *this;
  }
  /// The enum's values with their texts from the enum's own ToString (one list of names).
  template <typename ToText>
  FieldRef& Enum(std::initializer_list<Element> values, ToText to_text) {
    for (const Element& value : values) enum_table_.emplace_back(std::string(to_text(value)), value);
    return *this;
  }
  /// The same from a list of values (e.g. AllTerminations()).
  template <typename ToText>
  FieldRef& Enum(const std::vector<Element>& values, ToText to_text) {
    for (const Element& value : values) enum_table_.emplace_back(std::string(to_text(value)), value);
    return *this;
  }
  FieldRef& Required() {
    required_ = true;
    return *this;
  }
  FieldRef& AllowInfinity() {
    allow_infinity_ = true;
    return *this;
  }
  /// NaN is a value of this double field ("not set", e.g. a speed left free): written as JSON
  /// null, read from JSON null and YAML null / ~; the other rules apply to the other values.
  FieldRef& AllowNan() {
    allow_nan_ = true;
    return *this;
  }
  FieldRef& Doc(std::string_view doc) {
    doc_ = doc;
    return *this;
  }
  FieldRef& Unit(std::string_view unit) {
    unit_ = unit;
    return *this;
  }

  const std::string& name() const { return name_; }
  T* value() const { return value_; }
  bool required() const { return required_; }
  bool allow_infinity() const { return allow_infinity_; }
  bool allow_nan() const { return allow_nan_; }
  const std::string& doc() const { return doc_; }
  const std::string& unit() const { return unit_; }
  const std::vector<std::string>& choices() const { return choices_; }
  const std::vector<std::pair<std::string, Element>>& enum_table() const { return enum_table_; }

  /// The problem with one element's value under this field's rules, or "" if it is fine.
  std::string Violation(const Element& v) const;
  /// The rule as text for the schema: ">= 1", "> 0", "in [0, 1]", "one of a, b", or "".
  std::string RuleText() const;
  /// An enum value's text; "" if it is not in the table.
  std::string EnumText(const Element& v) const;
  /// The enum value for `text`, or nullopt.
  std::optional<Element> EnumValue(std::string_view text) const;
  /// "a, b, c": the enum's texts or the string choices.
  std::string ChoiceList() const;

 private:
  FieldRef& Lower(double lower, bool strict) {
    lower_ = lower;
    lower_strict_ = strict;
    return *this;
  }

  std::string name_;
  T* value_;
  double lower_ = -std::numeric_limits<double>::infinity();
  double upper_ = std::numeric_limits<double>::infinity();
  bool lower_strict_ = false;
  bool upper_strict_ = false;
  bool required_ = false;
  bool allow_infinity_ = false;
  bool allow_nan_ = false;
  std::string doc_, unit_;
  std::vector<std::string> choices_;
  std::vector<std::pair<std::string, Element>> enum_table_;
};

/// The field `name` of a struct, whose value lives at `value`.
template <typename T>
FieldRef<T> Field(std::string_view name, T* value) {
  return FieldRef<T>(name, value);
}

namespace internal {

/// Shortest text that reads back to the same double ("inf", "-inf", "nan" for the others).
std::string NumberText(double value);
/// "path.key" (or "key" for an empty path).
std::string JoinPath(std::string_view path, std::string_view key);

}  // namespace internal

template <typename T>
std::string FieldRef<T>::Violation(const Element& v) const {
  if constexpr (std::same_as<Element, double> || std::same_as<Element, int>) {
    const double x = static_cast<double>(v);
    if (std::isnan(x)) return allow_nan_ ? "" : "is not a number";
    if (std::isinf(x) && !allow_infinity_) return "must be finite, got " + internal::NumberText(x);
    if (lower_strict_ ? !(x > lower_) : !(x >= lower_)) {
      return "must be " + std::string(lower_strict_ ? "> " : ">= ") +
             internal::NumberText(lower_) + ", got " + internal::NumberText(x);
    }
    if (upper_strict_ ? !(x < upper_) : !(x <= upper_)) {
      return "must be " + std::string(upper_strict_ ? "< " : "<= ") +
             internal::NumberText(upper_) + ", got " + internal::NumberText(x);
    }
  } else if constexpr (std::same_as<Element, std::string>) {
    if (!choices_.empty()) {
      bool found = false;
      for (const std::string& c : choices_) found = found || c == v;
      if (!found) return "must be one of " + ChoiceList() + ", got " + QuoteForMessage(v);
    }
  } else if constexpr (std::is_enum_v<Element>) {
    if (EnumText(v).empty()) return "holds a value outside its table (" + ChoiceList() + ")";
  }
  return "";
}

template <typename T>
std::string FieldRef<T>::RuleText() const {
  if (!choices_.empty() || !enum_table_.empty()) return "one of " + ChoiceList();
  const bool has_lower = std::isfinite(lower_), has_upper = std::isfinite(upper_);
  using internal::NumberText;
  if (has_lower && has_upper) {
    return std::string(lower_strict_ ? "in (" : "in [") + NumberText(lower_) + ", " +
           NumberText(upper_) + (upper_strict_ ? ")" : "]");
  }
  if (has_lower) return std::string(lower_strict_ ? "> " : ">= ") + NumberText(lower_);
  if (has_upper) return std::string(upper_strict_ ? "< " : "<= ") + NumberText(upper_);
  return "";
}

template <typename T>
std::string FieldRef<T>::EnumText(const Element& v) const {
  for (const auto& [text, value] : enum_table_) {
    if (value == v) return text;
  }
  return "";
}

template <typename T>
auto FieldRef<T>::EnumValue(std::string_view text) const -> std::optional<Element> {
  for (const auto& [t, value] : enum_table_) {
    if (t == text) return value;
  }
  return std::nullopt;
}

template <typename T>
std::string FieldRef<T>::ChoiceList() const {
  std::string list;
  for (const auto& [text, value] : enum_table_) list += (list.empty() ? "" : ", ") + text;
  for (const std::string& c : choices_) list += (list.empty() ? "" : ", ") + c;
  return list;
}

template <Serializable T>
void ReadFields(const YAML::Node& node, std::string_view file_name, std::string_view path,
                T* object);
template <Serializable T>
void FieldsFromJson(const nlohmann::json& json, std::string_view what, T* object);

namespace internal {

/// Reads a YAML map through a struct's Serialize.
class YamlFieldReader {
 public:
  YamlFieldReader(const YAML::Node& node, std::string_view file_name, std::string_view path)
      : reader_(node, std::string(file_name), std::string(path)),
        file_name_(file_name),
        path_(path) {}

  template <typename T>
  void Visit(const FieldRef<T>& field) {
    const std::string where = reader_.Field(field.name());
    const std::optional<YAML::Node> node = reader_.Optional(field.name());
    if (!node) {
      if (field.required()) {
        FailAt(reader_.node(), file_name_, where, "is required but missing");
      }
      return;
    }
    if constexpr (IsVector<T>::value) {
      if (!node->IsSequence()) FailAt(*node, file_name_, where, "expected a list");
      T values;
      values.reserve(node->size());
      for (std::size_t i = 0; i < node->size(); ++i) {
        values.emplace_back();
        ReadOne(field, (*node)[i], where + "[" + std::to_string(i) + "]", &values.back());
      }
      *field.value() = std::move(values);
    } else {
      ReadOne(field, *node, where, field.value());
    }
  }

  void Finish() const { reader_.Finish(); }

 private:
  template <typename T, typename E>
  void ReadOne(const FieldRef<T>& field, const YAML::Node& node, const std::string& where,
               E* out) {
    if constexpr (Serializable<E>) {
      ReadFields(node, file_name_, where, out);
      return;
    } else if constexpr (std::same_as<E, bool>) {
      const std::string text = ScalarText(node, file_name_, where);
      if (text != "true" && text != "false") {
        FailAt(node, file_name_, where, "expected true or false, got " + QuoteForMessage(text));
      }
      *out = text == "true";
    } else if constexpr (std::same_as<E, int>) {
      const double value = ScalarNumber(node, file_name_, where);
      if (value != std::floor(value) || std::abs(value) > 2e9) {
        FailAt(node, file_name_, where, "expected an integer, got " + QuoteForMessage(node.Scalar()));
      }
      *out = static_cast<int>(value);
    } else if constexpr (std::same_as<E, double>) {
      if (field.allow_nan() && node.IsNull()) {
        *out = std::numeric_limits<double>::quiet_NaN();
        return;
      }
      const std::string text = ScalarText(node, file_name_, where);
      if (field.allow_infinity() && (text == ".inf" || text == "inf" || text == "+.inf")) {
        *out = std::numeric_limits<double>::infinity();
      } else if (field.allow_infinity() && (text == "-.inf" || text == "-inf")) {
        *out = -std::numeric_limits<double>::infinity();
      } else {
        *out = ScalarNumber(node, file_name_, where);
      }
    } else if constexpr (std::same_as<E, std::string>) {
      *out = ScalarText(node, file_name_, where);
    } else {
      static_assert(std::is_enum_v<E>);
      const std::string text = ScalarText(node, file_name_, where);
      const std::optional<E> value = field.EnumValue(text);
      if (!value) {
        FailAt(node, file_name_, where,
               "must be one of " + field.ChoiceList() + ", got " + QuoteForMessage(text));
      }
      *out = *value;
    }
    const std::string problem = field.Violation(*out);
    if (!problem.empty()) FailAt(node, file_name_, where, problem);
  }

  MapReader reader_;
  std::string file_name_;
  std::string path_;
};

/// Writes a struct through its Serialize into a JSON object.
class JsonFieldWriter {
 public:
  explicit JsonFieldWriter(nlohmann::json* out) : out_(out) {}

  template <typename T>
  void Visit(const FieldRef<T>& field) {
    if constexpr (IsVector<T>::value) {
      nlohmann::json list = nlohmann::json::array();
      for (const auto& v : *field.value()) list.push_back(One(field, v));
      (*out_)[field.name()] = std::move(list);
    } else {
      (*out_)[field.name()] = One(field, *field.value());
    }
  }

 private:
  template <typename T, typename E>
  static nlohmann::json One(const FieldRef<T>& field, const E& v) {
    if constexpr (Serializable<E>) {
      nlohmann::json object = nlohmann::json::object();
      JsonFieldWriter writer(&object);
      const_cast<E&>(v).Serialize(&writer);
      return object;
    } else if constexpr (std::same_as<E, double>) {
      if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
      if (std::isnan(v)) return nullptr;
      return v;
    } else if constexpr (std::is_enum_v<E>) {
      return field.EnumText(v);
    } else {
      return v;
    }
  }

  nlohmann::json* out_;
};

/// Reads a JSON object through a struct's Serialize, as strictly as YamlFieldReader.
class JsonFieldReader {
 public:
  JsonFieldReader(const nlohmann::json& json, std::string_view what, std::string_view path)
      : json_(json), what_(what), path_(path) {
    if (!json_.is_object()) Fail(path_.empty() ? "(root)" : path_, "expected an object");
  }

  template <typename T>
  void Visit(const FieldRef<T>& field) {
    const std::string where = JoinPath(path_, field.name());
    asked_.push_back(field.name());
    const auto it = json_.find(field.name());
    if (it == json_.end()) {
      if (field.required()) Fail(where, "is required but missing");
      return;
    }
    if constexpr (IsVector<T>::value) {
      if (!it->is_array()) Fail(where, "expected a list");
      T values;
      for (std::size_t i = 0; i < it->size(); ++i) {
        values.emplace_back();
        ReadOne(field, (*it)[i], where + "[" + std::to_string(i) + "]", &values.back());
      }
      *field.value() = std::move(values);
    } else {
      ReadOne(field, *it, where, field.value());
    }
  }

  void Finish() const {
    for (auto it = json_.begin(); it != json_.end(); ++it) {
      bool known = false;
      for (const std::string& k : asked_) known = known || k == it.key();
      if (known) continue;
      std::string allowed;
      for (const std::string& k : asked_) allowed += (allowed.empty() ? "" : ", ") + k;
      Fail(JoinPath(path_, it.key()), "unknown key (allowed here: " + allowed + ")");
    }
  }

 private:
  [[noreturn]] void Fail(std::string_view where, std::string_view problem) const {
    PRIMER_THROW(what_, ": field '", where, "': ", problem);
  }

  template <typename T, typename E>
  void ReadOne(const FieldRef<T>& field, const nlohmann::json& j, const std::string& where,
               E* out) const {
    if constexpr (Serializable<E>) {
      JsonFieldReader reader(j, what_, where);
      out->Serialize(&reader);
      reader.Finish();
      return;
    } else if constexpr (std::same_as<E, bool>) {
      if (!j.is_boolean()) Fail(where, "expected true or false");
      *out = j.get<bool>();
    } else if constexpr (std::same_as<E, int>) {
      if (!j.is_number_integer()) Fail(where, "expected an integer");
      const auto value = j.get<long long>();
      if (value > 2000000000LL || value < -2000000000LL) Fail(where, "integer out of range");
      *out = static_cast<int>(value);
    } else if constexpr (std::same_as<E, double>) {
      if (j.is_null() && field.allow_nan()) {
        *out = std::numeric_limits<double>::quiet_NaN();
        return;
      }
      if (j.is_string() && field.allow_infinity() &&
          (j.get<std::string>() == "inf" || j.get<std::string>() == "-inf")) {
        *out = j.get<std::string>() == "inf" ? std::numeric_limits<double>::infinity()
                                             : -std::numeric_limits<double>::infinity();
      } else {
        if (!j.is_number()) Fail(where, "expected a number");
        *out = j.get<double>();
      }
    } else if constexpr (std::same_as<E, std::string>) {
      if (!j.is_string()) Fail(where, "expected a string");
      *out = j.get<std::string>();
    } else {
      static_assert(std::is_enum_v<E>);
      if (!j.is_string()) Fail(where, "expected one of " + field.ChoiceList());
      const std::optional<E> value = field.EnumValue(j.get<std::string>());
      if (!value) {
        Fail(where, "must be one of " + field.ChoiceList() + ", got " +
                        QuoteForMessage(j.get<std::string>()));
      }
      *out = *value;
    }
    const std::string problem = field.Violation(*out);
    if (!problem.empty()) Fail(where, problem);
  }

  const nlohmann::json& json_;
  std::string what_;
  std::string path_;
  std::vector<std::string> asked_;
};

/// Checks every field's rules; keeps the first violation.
class FieldChecker {
 public:
  explicit FieldChecker(std::string path) : path_(std::move(path)) {}

  template <typename T>
  void Visit(const FieldRef<T>& field) {
    if (!problem_.empty()) return;
    const std::string where = JoinPath(path_, field.name());
    if constexpr (IsVector<T>::value) {
      for (std::size_t i = 0; i < field.value()->size() && problem_.empty(); ++i) {
        CheckOne(field, (*field.value())[i], where + "[" + std::to_string(i) + "]");
      }
    } else {
      CheckOne(field, *field.value(), where);
    }
  }

  const std::string& problem() const { return problem_; }

 private:
  template <typename T, typename E>
  void CheckOne(const FieldRef<T>& field, const E& v, const std::string& where) {
    if constexpr (Serializable<E>) {
      FieldChecker inner(where);
      const_cast<E&>(v).Serialize(&inner);
      problem_ = inner.problem();
    } else {
      const std::string problem = field.Violation(v);
      if (!problem.empty()) problem_ = "field '" + where + "': " + problem;
    }
  }

  std::string path_;
  std::string problem_;
};

/// Lists a struct's fields (from a default-constructed instance: its defaults).
class FieldLister {
 public:
  FieldLister(std::string path, std::vector<FieldInfo>* out) : path_(std::move(path)), out_(out) {}

  template <typename T>
  void Visit(const FieldRef<T>& field) {
    using E = typename FieldRef<T>::Element;
    FieldInfo info;
    info.path = JoinPath(path_, field.name());
    info.unit = field.unit();
    info.doc = field.doc();
    info.rule = field.RuleText();
    info.required = field.required();
    info.type = TypeName<E>(field);
    if constexpr (IsVector<T>::value) {
      info.type = "list of " + info.type;
      std::string text;
      if constexpr (!Serializable<E>) {
        for (const auto& v : *field.value()) text += (text.empty() ? "" : ", ") + Text(field, v);
      }
      info.default_text = "[" + text + "]";
    } else if constexpr (!Serializable<E>) {
      info.default_text = Text(field, *field.value());
    }
    out_->push_back(info);
    if constexpr (Serializable<E>) {
      E element{};
      FieldLister inner(info.path + (IsVector<T>::value ? "[]" : ""), out_);
      if constexpr (IsVector<T>::value) {
        element.Serialize(&inner);
      } else {
        field.value()->Serialize(&inner);
      }
    }
  }

 private:
  template <typename E, typename T>
  static std::string TypeName(const FieldRef<T>& field) {
    if constexpr (Serializable<E>) return "map";
    if constexpr (std::same_as<E, bool>) return "bool";
    if constexpr (std::same_as<E, int>) return "integer";
    if constexpr (std::same_as<E, double>) return "number";
    if constexpr (std::same_as<E, std::string>) {
      return field.choices().empty() ? "string" : "one of " + field.ChoiceList();
    }
    if constexpr (std::is_enum_v<E>) return "one of " + field.ChoiceList();
    return "";
  }

  template <typename T, typename E>
  static std::string Text(const FieldRef<T>& field, const E& v) {
    if constexpr (std::same_as<E, bool>) return v ? "true" : "false";
    if constexpr (std::same_as<E, int>) return std::to_string(v);
    if constexpr (std::same_as<E, double>) return NumberText(v);
    if constexpr (std::same_as<E, std::string>) return v;
    if constexpr (std::is_enum_v<E>) return field.EnumText(v);
    return "";
  }

  std::string path_;
  std::vector<FieldInfo>* out_;
};

}  // namespace internal

/// Reads the YAML map `node` into `object`: a missing key keeps the default (unless the field
/// is Required); an unknown key, a wrong type or a value against a rule throws primer::Error
/// "file:line:column: field 'path.key': <problem>". `path` names the map ("" for the root).
template <Serializable T>
void ReadFields(const YAML::Node& node, std::string_view file_name, std::string_view path,
                T* object) {
  internal::YamlFieldReader reader(node, file_name, path);
  object->Serialize(&reader);
  reader.Finish();
}

/// Every field of `object` as a JSON object (enums as their text, ±infinity as "inf"/"-inf",
/// NaN as null).
template <Serializable T>
nlohmann::json FieldsToJson(const T& object) {
  nlohmann::json json = nlohmann::json::object();
  internal::JsonFieldWriter writer(&json);
  const_cast<T&>(object).Serialize(&writer);
  return json;
}

/// Reads a JSON object into `object`, as strictly as ReadFields; messages start with `what`
/// (e.g. "evaluations.jsonl:12") and name the field path.
template <Serializable T>
void FieldsFromJson(const nlohmann::json& json, std::string_view what, T* object) {
  internal::JsonFieldReader reader(json, what, "");
  object->Serialize(&reader);
  reader.Finish();
}

/// True if every field of `object` satisfies its rules; otherwise false and, if `why` is
/// non-null, "field 'path.key': <problem>" for the first that does not.
template <Serializable T>
bool CheckFields(const T& object, std::string* why) {
  internal::FieldChecker checker("");
  const_cast<T&>(object).Serialize(&checker);
  if (checker.problem().empty()) return true;
  if (why != nullptr) *why = checker.problem();
  return false;
}

/// The schema of T: one FieldInfo per field (nested structs' fields follow their own line),
/// with T's defaults.
template <Serializable T>
std::vector<FieldInfo> ListFields() {
  T defaults{};
  std::vector<FieldInfo> fields;
  internal::FieldLister lister("", &fields);
  defaults.Serialize(&lister);
  return fields;
}

/// ListFields as aligned text for --help: "  path  type  [rule]  (unit)  default  doc".
std::string FormatFieldList(const std::vector<FieldInfo>& fields);

}  // namespace primer
