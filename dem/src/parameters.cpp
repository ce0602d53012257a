#include "demfem/dem/parameters.hpp"

#include <fmt/format.h>
#include <toml++/toml.h>

#include <cmath>
#include <functional>
#include <sstream>

#include "demfem/common/case_table.hpp"
#include "demfem/common/error.hpp"

namespace demfem::dem {
namespace {

using Json = nlohmann::json;

/// One accepted key: how to set it from a TOML value and how to report it.
struct Key {
  std::string name;
  std::function<void(DemParameters&, const toml::node&)> set;
  std::function<Json(const DemParameters&)> get;
};

double as_number(const std::string& name, const toml::node& node) {
  if (const auto v = node.value<double>()) return *v;
  throw InputError(fmt::format("dem parameter {} must be a number", name));
}

std::string as_string(const std::string& name, const toml::node& node) {
  if (const auto v = node.value<std::string>()) return *v;
  throw InputError(fmt::format("dem parameter {} must be a string", name));
}

/// A numeric key bound to one double (or several, e.g. damping ratios shared by both linear groups).
Key number_key(const std::string& name, std::function<std::vector<double*>(DemParameters&)> fields) {
  return {name,
          [name, fields](DemParameters& p, const toml::node& node) {
            const double value = as_number(name, node);
            for (double* field : fields(p)) *field = value;
          },
          [fields](const DemParameters& p) {
            const double value = *fields(const_cast<DemParameters&>(p)).front();
            return std::isnan(value) ? Json("auto") : Json(value);
          }};
}

Key bool_key(const std::string& name, std::function<bool&(DemParameters&)> field) {
  return {name,
          [name, field](DemParameters& p, const toml::node& node) {
            const auto v = node.value_exact<bool>();
            if (!v) throw InputError(fmt::format("dem parameter {} must be true or false", name));
            field(p) = *v;
          },
          [field](const DemParameters& p) { return Json(field(const_cast<DemParameters&>(p))); }};
}

/// A string key with a fixed set of choices mapped onto an enum.
template <class Enum>
Key choice_key(const std::string& name, std::vector<std::pair<std::string, Enum>> choices,
               std::function<Enum&(DemParameters&)> field) {
  return {name,
          [name, choices, field](DemParameters& p, const toml::node& node) {
            const std::string text = as_string(name, node);
            std::string known;
            for (const auto& [label, value] : choices) {
              if (label == text) {
                field(p) = value;
                return;
              }
              known += (known.empty() ? "" : ", ") + label;
            }
            throw InputError(fmt::format("dem parameter {} = '{}' is not one of {}", name, text, known));
          },
          [choices, field](const DemParameters& p) {
            const Enum value = field(const_cast<DemParameters&>(p));
            for (const auto& [label, v] : choices)
              if (v == value) return Json(label);
            return Json(nullptr);
          }};
}

const std::vector<Key>& keys() {
  static const std::vector<Key> all = [] {
    std::vector<Key> k;
    auto one = [](auto accessor) {
      return [accessor](DemParameters& p) { return std::vector<double*>{&accessor(p)}; };
    };
    // Parallel bond group (Table 1).
    k.push_back(
        number_key("bond_young_modulus", one([](DemParameters& p) -> double& { return p.engine.bond.young_modulus; })));
    k.push_back(number_key("bond_stiffness_ratio",
                           one([](DemParameters& p) -> double& { return p.engine.bond.stiffness_ratio; })));
    k.push_back(number_key("bond_tensile_strength",
                           one([](DemParameters& p) -> double& { return p.engine.bond.tensile_strength; })));
    k.push_back(number_key("bond_cohesion", one([](DemParameters& p) -> double& { return p.engine.bond.cohesion; })));
    k.push_back(number_key("bond_friction_angle",
                           one([](DemParameters& p) -> double& { return p.engine.bond.friction_angle; })));
    k.push_back(number_key("bond_radius_multiplier",
                           one([](DemParameters& p) -> double& { return p.engine.bond.radius_multiplier; })));
    k.push_back(number_key("bond_moment_contribution",
                           one([](DemParameters& p) -> double& { return p.engine.bond.moment_contribution; })));
    k.push_back(choice_key<BondRule>("bond_rule",
                                     {{"solid_neck", BondRule::kSolidNeck}, {"surface_gap", BondRule::kSurfaceGap}},
                                     [](DemParameters& p) -> BondRule& { return p.engine.bond_rule; }));
    k.push_back(number_key("bond_gap", one([](DemParameters& p) -> double& { return p.engine.bond_gap; })));
    // Linear group of the parallel-bond model.
    k.push_back(number_key("bonded_young_modulus",
                           one([](DemParameters& p) -> double& { return p.engine.bonded_linear.young_modulus; })));
    k.push_back(number_key("bonded_stiffness_ratio",
                           one([](DemParameters& p) -> double& { return p.engine.bonded_linear.stiffness_ratio; })));
    k.push_back(number_key("bonded_friction",
                           one([](DemParameters& p) -> double& { return p.engine.bonded_linear.friction; })));
    // Damp group: one pair of ratios for every linear contact.
    k.push_back(number_key("normal_damping_ratio", [](DemParameters& p) {
      return std::vector<double*>{&p.engine.bonded_linear.normal_damping_ratio,
                                  &p.engine.contact.of<LinearContactLaw>().normal_damping_ratio};
    }));
    k.push_back(number_key("shear_damping_ratio", [](DemParameters& p) {
      return std::vector<double*>{&p.engine.bonded_linear.shear_damping_ratio,
                                  &p.engine.contact.of<LinearContactLaw>().shear_damping_ratio};
    }));
    k.push_back(
        {"slip_limit",  // which force the Coulomb limit caps, for every linear contact
         [](DemParameters& p, const toml::node& node) {
           const std::string text = as_string("slip_limit", node);
           if (text != "spring" && text != "total")
             throw InputError(fmt::format("dem parameter slip_limit = '{}' is not one of spring, total", text));
           p.engine.bonded_linear.slip_limits_total_force =
               p.engine.contact.of<LinearContactLaw>().slip_limits_total_force = text == "total";
         },
         [](const DemParameters& p) {
           return Json(p.engine.contact.of<LinearContactLaw>().slip_limits_total_force ? "total" : "spring");
         }});
    // The contact law of walls and of contacts created during loading, and each law's keys (contact_laws.hpp).
    k.push_back({"contact_law",
                 [](DemParameters& p, const toml::node& node) {
                   p.engine.contact.select(as_string("contact_law", node));
                 },
                 [](const DemParameters& p) { return Json(p.engine.contact.selected_name()); }});
    ContactLaws{}.for_each([&](auto law, const auto&) {
      using Law = decltype(law);
      for (const auto& field : Law::fields()) {
        const auto member = field.member;
        k.push_back(number_key(std::string(Law::kKeyPrefix) + "_" + field.key, one([member](DemParameters& p) -> double& {
                                 return p.engine.contact.of<Law>().*member;
                               })));
      }
    });
    k.push_back(number_key("contact_reference_gap",
                           one([](DemParameters& p) -> double& { return p.engine.contact_reference_gap; })));
    // Bodies, integration, neighbour search.
    k.push_back(number_key("density", one([](DemParameters& p) -> double& { return p.engine.density; })));
    k.push_back(number_key("mass_scale", one([](DemParameters& p) -> double& { return p.engine.mass_scale; })));
    k.push_back(number_key("min_mass_radius", one([](DemParameters& p) -> double& { return p.engine.min_mass_radius; })));
    k.push_back(number_key("density_scaling_quantile",
                           one([](DemParameters& p) -> double& { return p.engine.density_scaling_quantile; })));
    k.push_back(number_key("local_damping", one([](DemParameters& p) -> double& { return p.engine.local_damping; })));
    k.push_back(choice_key<StiffnessLength>(
        "stiffness_length",
        {{"creation_distance", StiffnessLength::kCreationDistance}, {"radius_sum", StiffnessLength::kRadiusSum}},
        [](DemParameters& p) -> StiffnessLength& { return p.engine.stiffness_length; }));
    k.push_back(number_key("time_step", one([](DemParameters& p) -> double& { return p.engine.time_step; })));
    k.push_back(
        number_key("time_step_safety", one([](DemParameters& p) -> double& { return p.engine.time_step_safety; })));
    k.push_back(bool_key("time_step_beyond_estimate",
                         [](DemParameters& p) -> bool& { return p.engine.time_step_beyond_estimate; }));
    k.push_back(number_key("skin", one([](DemParameters& p) -> double& { return p.engine.skin; })));
    // Compression driver.
    k.push_back(choice_key<LateralBoundary>(
        "lateral_boundary",
        {{"free", LateralBoundary::kFree},
         {"walls", LateralBoundary::kWalls},
         {"periodic", LateralBoundary::kPeriodic}},
        [](DemParameters& p) -> LateralBoundary& { return p.compression.lateral_boundary; }));
    k.push_back(choice_key<Plates>("plates", {{"roller", Plates::kRoller}, {"clamped", Plates::kClamped}},
                                   [](DemParameters& p) -> Plates& { return p.compression.plates; }));
    k.push_back(number_key("loading_velocity",
                           one([](DemParameters& p) -> double& { return p.compression.loading_velocity; })));
    k.push_back(number_key("loading_transit_times",
                           one([](DemParameters& p) -> double& { return p.compression.loading_transit_times; })));
    k.push_back(number_key("bottom_wall", one([](DemParameters& p) -> double& { return p.compression.bottom_wall; })));
    k.push_back(number_key("top_wall", one([](DemParameters& p) -> double& { return p.compression.top_wall; })));
    k.push_back(number_key("modulus_strain_from",
                           one([](DemParameters& p) -> double& { return p.compression.modulus_strain_from; })));
    k.push_back(number_key("modulus_strain_to",
                           one([](DemParameters& p) -> double& { return p.compression.modulus_strain_to; })));
    k.push_back({"stress_rows",
                 [](DemParameters& p, const toml::node& node) {
                   const auto v = node.value<int64_t>();
                   if (!v || *v < 1 || *v > 1000000)
                     throw InputError("dem parameter stress_rows must be an integer in [1, 1e6]");
                   p.compression.stress_rows = static_cast<int>(*v);
                 },
                 [](const DemParameters& p) { return Json(p.compression.stress_rows); }});
    k.push_back(bool_key("record_hold", [](DemParameters& p) -> bool& { return p.compression.record_hold; }));
    k.push_back(number_key("hold_tolerance", one([](DemParameters& p) -> double& { return p.compression.hold_tolerance; })));
    k.push_back(number_key("hold_transit_times",
                           one([](DemParameters& p) -> double& { return p.compression.hold_transit_times; })));
    k.push_back(bool_key("hold_dashpots", [](DemParameters& p) -> bool& { return p.compression.hold_dashpots; }));
    k.push_back(number_key("pore_closing_ratio",
                           one([](DemParameters& p) -> double& { return p.compression.pore_closing_ratio; })));
    k.push_back(number_key("fragment_share",
                           one([](DemParameters& p) -> double& { return p.compression.fragment_share; })));
    return k;
  }();
  return all;
}

const Key& find_key(const std::string& name) {
  for (const Key& k : keys())
    if (k.name == name) return k;
  throw InputError(fmt::format("unknown dem parameter '{}'", name));
}


}  // namespace

void EngineParams::validate() const {
  bond.validate();
  bonded_linear.validate("bonded");
  contact.for_each([](auto law, const auto& params) {
    using Law = decltype(law);
    params.validate(Law::kKeyPrefix);
  });
  require_non_negative("bond_gap", bond_gap);
  require_non_negative("contact_reference_gap", contact_reference_gap);
  require_positive("density", density);
  require_positive("mass_scale", mass_scale);
  require_non_negative("min_mass_radius", min_mass_radius);
  require_non_negative("density_scaling_quantile", density_scaling_quantile);
  if (density_scaling_quantile >= 1.0) throw InputError("density_scaling_quantile must be below 1");
  require_non_negative("local_damping", local_damping);
  if (local_damping >= 1.0) throw InputError("local_damping must be below 1");
  require_non_negative("time_step", time_step);
  require_positive("time_step_safety", time_step_safety);
  if (time_step_safety > (time_step_beyond_estimate ? kMaxStepBeyondEstimate : 1.0))
    throw InputError(time_step_beyond_estimate
                         ? fmt::format("time_step_safety must not exceed {} even with time_step_beyond_estimate",
                                       kMaxStepBeyondEstimate)
                         : "time_step_safety must not exceed 1 (time_step_beyond_estimate = true lets a stability "
                           "study go past the stable estimate)");
  require_non_negative("skin", skin);
}

void CompressionParams::validate() const {
  require_non_negative("loading_velocity", loading_velocity);
  require_positive("loading_transit_times", loading_transit_times);
  for (const auto& [name, value] :
       {std::pair{"bottom_wall", bottom_wall}, std::pair{"top_wall", top_wall},
        std::pair{"modulus_strain_from", modulus_strain_from}, std::pair{"modulus_strain_to", modulus_strain_to}})
    if (std::isinf(value)) throw InputError(fmt::format("{} is not a finite number", name));
  if (!std::isnan(bottom_wall) && !std::isnan(top_wall) && !(top_wall > bottom_wall))
    throw InputError(fmt::format("walls overlap: top_wall {} is not above bottom_wall {}", top_wall, bottom_wall));
  if (!std::isnan(modulus_strain_from) && !std::isnan(modulus_strain_to) && !(modulus_strain_to > modulus_strain_from))
    throw InputError("modulus_strain_to must be greater than modulus_strain_from");
  require_positive("hold_tolerance", hold_tolerance);
  if (hold_tolerance >= 1.0) throw InputError("hold_tolerance must be below 1");
  require_positive("hold_transit_times", hold_transit_times);
  // A bond path is never shorter than the centre distance (triangle inequality): a ratio of 1 or less would
  // call every new contact pore-closing.
  if (!(pore_closing_ratio > 1.0) || !std::isfinite(pore_closing_ratio))
    throw InputError(fmt::format("pore_closing_ratio must be a finite number above 1, got {}", pore_closing_ratio));
  if (!(fragment_share > 0.0 && fragment_share <= 1.0))
    throw InputError(fmt::format("fragment_share must be a share of the spheres in (0, 1], got {}", fragment_share));
}

void set_parameter(DemParameters& params, const std::string& key, const std::string& value_text) {
  const Key& k = find_key(key);
  k.set(params, parse_assignment(key + "=" + value_text).value());
}

void apply_overrides(DemParameters& params, const std::vector<std::string>& assignments) {
  for (const std::string& assignment : assignments) {
    const Assignment parsed = parse_assignment(assignment);
    find_key(parsed.key).set(params, parsed.value());
  }
}

void read_dem_table(DemParameters& params, const CaseDocument& document) {
  const toml::table* dem = document.table("dem");
  if (!dem) return;
  for (const auto& [name, node] : *dem) {
    try {
      find_key(std::string(name.str())).set(params, node);
    } catch (const InputError& e) {
      throw InputError(fmt::format("{}: {}", document.path(), e.what()));
    }
  }
}

void load_case_parameters(DemParameters& params, const std::string& case_path) {
  read_dem_table(params, CaseDocument(case_path));
}

nlohmann::json to_json(const DemParameters& params) {
  Json j = Json::object();
  for (const Key& k : keys()) j[k.name] = k.get(params);
  return j;
}

std::vector<std::string> parameter_keys() {
  std::vector<std::string> names;
  for (const Key& k : keys()) names.push_back(k.name);
  return names;
}

std::vector<std::string> modulus_keys(const DemParameters& params) {
  std::vector<std::string> names = {"bond_young_modulus", "bonded_young_modulus"};
  params.engine.contact.visit([&](auto law, const auto&) {
    using Law = decltype(law);
    for (const auto& field : Law::fields())
      if (field.modulus) names.push_back(std::string(Law::kKeyPrefix) + "_" + field.key);
  });
  return names;
}

}  // namespace demfem::dem
