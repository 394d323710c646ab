#include "aero/quasi_steady.h"

#include "common/error.h"

namespace primer::aero {

std::string_view ToString(QuasiSteadyModel model) {
  switch (model) {
    case QuasiSteadyModel::kDickinson1999:
      return "dickinson1999";
    case QuasiSteadyModel::kAerobatLoadCell:
      return "aerobat_load_cell";
  }
  PRIMER_DEMAND(false);
  return {};
}

QuasiSteadyModel QuasiSteadyModelFromString(std::string_view text) {
  for (const QuasiSteadyModel m :
       {QuasiSteadyModel::kDickinson1999, QuasiSteadyModel::kAerobatLoadCell}) {
    if (ToString(m) == text) return m;
  }
  PRIMER_THROW("quasi_steady_model '", text, "' is not one of: dickinson1999, aerobat_load_cell");
}

}  // namespace primer::aero
