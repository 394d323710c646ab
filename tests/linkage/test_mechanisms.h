#pragma once

// Mechanisms used by the linkage tests: the built-in Aerobat and files under data/.

#include <string>

#include "linkage/mechanism_io.h"

namespace primer::linkage::testing {

inline std::string DataPath(const std::string& file) {
  return std::string(PRIMER_SOURCE_DIR) + "/tests/linkage/data/" + file;
}

inline Mechanism TestMechanism(const std::string& name) {
  return name == "aerobat" ? LoadMechanism("aerobat") : LoadMechanism(DataPath(name + ".yaml"));
}

}  // namespace primer::linkage::testing
