#include "support/mujoco_aerobat.h"

#include <cstring>
#include <sstream>
#include <vector>

namespace primer::testing {
namespace {

std::string Vec(const Vector3d& v) {
  std::ostringstream out;
  out.precision(17);
  out << v[0] << ' ' << v[1] << ' ' << v[2];
  return out.str();
}

Vector3d Mirror(const Vector3d& v) { return Vector3d(v[0], -v[1], v[2]); }

struct InertiaOverride {
  std::string body;
  Vector3d inertia;
};

// The MJCF with every part's inertia inside MuJoCo's triangle inequality, and the plant's
// values to write back after compiling (LoadAerobatMujoco).
std::string Balanced(const plant::PlantModel& model, std::string xml,
                     std::vector<InertiaOverride>* overrides) {
  const plant::PlantParameters& par = model.parameters();
  const std::pair<const char*, const plant::MassProperties*> parts[] = {
      {"body", &par.body}, {"humerus", &par.humerus}, {"radius", &par.radius}};
  for (const auto& [name, mp] : parts) {
    Vector3d i = mp->inertia_kgm2;
    bool changed = false;
    for (int a = 0; a < 3; ++a) {
      const double others = i[(a + 1) % 3] + i[(a + 2) % 3];
      if (i[a] > others) {
        i[a] = others;
        changed = true;
      }
    }
    if (!changed) continue;
    const std::string from = "diaginertia='" + Vec(mp->inertia_kgm2) + "'";
    const std::string to = "diaginertia='" + Vec(i) + "'";
    for (size_t at = xml.find(from); at != std::string::npos; at = xml.find(from, at)) {
      xml.replace(at, from.size(), to);
    }
    if (std::strcmp(name, "body") == 0) {
      overrides->push_back({"body", mp->inertia_kgm2});
    } else {
      overrides->push_back({std::string(name) + "_left", mp->inertia_kgm2});
      overrides->push_back({std::string(name) + "_right", mp->inertia_kgm2});
    }
  }
  return xml;
}

}  // namespace

std::string AerobatMjcf(const plant::PlantModel& model, bool gravity, bool joint_damping,
                        double time_step_s) {
  const plant::PlantParameters& par = model.parameters();
  auto inertial = [](const Vector3d& pos, const plant::MassProperties& mp) {
    std::ostringstream out;
    out.precision(17);
    out << "<inertial pos='" << Vec(pos) << "' mass='" << mp.mass_kg << "' diaginertia='"
        << Vec(mp.inertia_kgm2) << "'/>";
    return out.str();
  };
  std::ostringstream x;
  x.precision(17);
  x << "<mujoco model='aerobat_crosscheck'>"
    << "<compiler angle='radian' inertiafromgeom='false' boundmass='0' boundinertia='0'/>"
    << "<option timestep='" << time_step_s << "' integrator='RK4' gravity='0 0 "
    << (gravity ? -par.gravity_mps2 : 0.0) << "'>"
    << "<flag contact='disable' constraint='disable'/></option>"
    << "<worldbody><body name='body'><freejoint name='root'/>"
    << inertial(Vector3d::Zero(), par.body);
  for (int side = 0; side < 2; ++side) {
    const char* wing = side == 0 ? "left" : "right";
    auto m = [side](const Vector3d& v) { return side == 0 ? v : Mirror(v); };
    const char* axis = side == 0 ? "1 0 0" : "-1 0 0";
    const double cs = joint_damping ? par.shoulder_damping_nms : 0.0;
    const double ce = joint_damping ? par.elbow_damping_nms : 0.0;
    x << "<body name='humerus_" << wing << "' pos='" << Vec(m(model.shoulder_B())) << "'>"
      << "<joint name='shoulder_" << wing << "' type='hinge' axis='" << axis << "' damping='" << cs
      << "'/>" << inertial(m(model.humerus_com_H()), par.humerus) << "<body name='radius_" << wing
      << "' pos='" << Vec(m(model.elbow_H())) << "'>"
      << "<joint name='elbow_" << wing << "' type='hinge' axis='" << axis << "' damping='" << ce
      << "'/>" << inertial(m(model.radius_com_R()), par.radius) << "</body></body>";
  }
  x << "</body></worldbody></mujoco>";
  return x.str();
}

MujocoModel LoadAerobatMujoco(const plant::PlantModel& model, bool gravity, bool joint_damping,
                              double time_step_s, std::string* error) {
  std::vector<InertiaOverride> overrides;
  const std::string xml =
      Balanced(model, AerobatMjcf(model, gravity, joint_damping, time_step_s), &overrides);
  auto vfs = std::make_unique<mjVFS>();
  mj_defaultVFS(vfs.get());
  const char* kFile = "aerobat_crosscheck.xml";
  if (mj_makeEmptyFileVFS(vfs.get(), kFile, static_cast<int>(xml.size())) != 0) {
    *error = "MuJoCo: cannot make the in-memory file";
    mj_deleteVFS(vfs.get());
    return nullptr;
  }
  const int index = mj_findFileVFS(vfs.get(), kFile);
  std::memcpy(vfs->filedata[index], xml.data(), xml.size());
  char message[1000] = "";
  MujocoModel m(mj_loadXML(kFile, vfs.get(), message, sizeof(message)));
  mj_deleteVFS(vfs.get());
  if (m == nullptr) {
    *error = std::string("MuJoCo: ") + message + "\n" + xml;
    return nullptr;
  }
  for (const InertiaOverride& o : overrides) {
    const int id = mj_name2id(m.get(), mjOBJ_BODY, o.body.c_str());
    if (id < 0) {
      *error = "MuJoCo model has no body '" + o.body + "'";
      return nullptr;
    }
    for (int a = 0; a < 3; ++a) m->body_inertia[3 * id + a] = o.inertia[a];
  }
  return m;
}

}  // namespace primer::testing
