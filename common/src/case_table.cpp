#include "demfem/common/case_table.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem {

const toml::node* TableReader::find(const std::string& key) {
  seen_.insert(key);
  return table_->get(key);
}

double TableReader::number(const std::string& key, double fallback) {
  const toml::node* node = find(key);
  if (!node) return fallback;
  if (auto v = node->value<double>()) return require_finite(name(key), *v);
  throw InputError(fmt::format("{} must be a number", name(key)));
}

long long TableReader::integer(const std::string& key, long long fallback, long long least, long long most) {
  const double v = number(key, double(fallback));
  if (v != std::floor(v) || v < double(least) || v > double(most))
    throw InputError(fmt::format("{} must be a whole number from {} to {}", name(key), least, most));
  return static_cast<long long>(v);
}

std::string TableReader::string(const std::string& key, const std::string& fallback) {
  const toml::node* node = find(key);
  if (!node) return fallback;
  if (auto v = node->value<std::string>()) return *v;
  throw InputError(fmt::format("{} must be a string", name(key)));
}

bool TableReader::boolean(const std::string& key, bool fallback) {
  const toml::node* node = find(key);
  if (!node) return fallback;
  if (!node->is_boolean()) throw InputError(name(key) + " must be true or false");
  return node->as_boolean()->get();
}

std::vector<double> TableReader::numbers(const std::string& key) {
  const toml::node* node = find(key);
  if (!node) return {};
  const toml::array* array = node->as_array();
  if (!array) throw InputError(fmt::format("{} must be an array of numbers", name(key)));
  std::vector<double> out;
  for (const toml::node& item : *array) {
    auto v = item.value<double>();
    if (!v) throw InputError(fmt::format("{} must be an array of numbers", name(key)));
    out.push_back(require_finite(name(key), *v));
  }
  return out;
}

const toml::table* TableReader::table(const std::string& key) {
  const toml::node* node = find(key);
  if (!node) return nullptr;
  if (!node->as_table()) throw InputError(fmt::format("{} must be a table", name(key)));
  return node->as_table();
}

std::vector<std::string> TableReader::keys() const {
  std::vector<std::string> out;
  for (const auto& [key, node] : *table_) out.emplace_back(key.str());
  return out;
}

void TableReader::reject_unknown() const {
  for (const auto& [key, node] : *table_)
    if (!seen_.count(std::string(key.str()))) throw InputError(fmt::format("unknown key {}", name(std::string(key.str()))));
}

CaseDocument::CaseDocument(const std::string& path)
    : CaseDocument(path,
                   {"name", "description", "geometry", "spheres", "points", "loading", "tolerances", "section", "reference_check",
                    "sweep", "crops", "quick", "dem", "fem", "mesh", "properties", "fracture", "stability"},
                   "case") {}

CaseDocument::CaseDocument(const std::string& path, const std::vector<std::string>& entries, const std::string& kind) : path_(path) {
  if (!std::filesystem::exists(path)) throw InputError(fmt::format("{} file {} does not exist", kind, path));
  try {
    root_ = toml::parse_file(path);
  } catch (const toml::parse_error& e) {
    throw InputError(fmt::format("{}:{}: {}", path, e.source().begin.line, e.description()));
  }
  for (const auto& [key, node] : root_)
    if (std::find(entries.begin(), entries.end(), key.str()) == entries.end())
      throw InputError(fmt::format("{}: unknown table or key [{}] (a {} file holds {})", path, key.str(), kind, fmt::join(entries, ", ")));
}

const toml::table* CaseDocument::table(const std::string& name) const {
  const toml::node* node = root_.get(name);
  if (!node) return nullptr;
  if (!node->as_table()) throw InputError(fmt::format("{}: [{}] must be a table", path_, name));
  return node->as_table();
}

Assignment parse_assignment(const std::string& text) {
  const std::size_t eq = text.find('=');
  if (eq == std::string::npos || eq == 0) throw InputError(fmt::format("--set needs key=value, got '{}'", text));
  Assignment a;
  a.key = text.substr(0, eq);
  const std::string value = text.substr(eq + 1);
  try {
    a.holder = toml::parse("value = " + value);
  } catch (const toml::parse_error&) {
    try {
      a.holder = toml::parse("value = \"" + value + "\"");
    } catch (const toml::parse_error&) {
      throw InputError(fmt::format("--set {}: cannot read the value '{}'", a.key, value));
    }
  }
  return a;
}

std::optional<std::array<double, 3>> case_geometry_box(const CaseDocument& document) {
  const toml::table* geometry = document.table("geometry");
  if (!geometry) return std::nullopt;
  const auto numbers = [&](const char* key) {
    std::vector<double> values;
    if (const toml::array* array = geometry->get_as<toml::array>(key))
      for (const toml::node& v : *array) values.push_back(v.value<double>().value_or(0.0));
    return values;
  };
  if (const std::vector<double> crop = numbers("crop"); crop.size() == 6) return std::array<double, 3>{crop[3], crop[4], crop[5]};
  if (const std::vector<double> dims = numbers("dims"); dims.size() == 3) return std::array<double, 3>{dims[0], dims[1], dims[2]};
  if (geometry->get_as<std::string>("source") && geometry->get_as<std::string>("source")->get() == "generator") {
    const double size = (*geometry)["size"].value<double>().value_or(100.0);
    return std::array<double, 3>{size, size, size};
  }
  return std::nullopt;
}

std::vector<CasePoint> read_case_points(const CaseDocument& document) {
  std::vector<CasePoint> points;
  const toml::table* table = document.table("points");
  if (!table) return points;
  try {
    TableReader r(*table, "points");
    const std::string units = r.string("units", "voxels");
    if (units != "voxels" && units != "box_fraction")
      throw InputError(fmt::format("points.units = \"{}\": use \"voxels\" or \"box_fraction\"", units));
    const bool fractions = units == "box_fraction";
    const std::optional<std::array<double, 3>> box = fractions ? case_geometry_box(document) : std::nullopt;
    if (fractions && !box)
      throw InputError("points.units = \"box_fraction\" needs the image box in [geometry] (dims, crop or a generator's size): give "
                       "dims, or the points in voxels");
    for (const std::string& id : r.keys()) {
      if (id == "units" || id == "clearance") continue;
      const std::vector<double> xyz = r.numbers(id);
      if (xyz.size() != 3) throw InputError(fmt::format("points.{} needs three coordinates [x, y, z]", id));
      CasePoint p{id, {xyz[0], xyz[1], xyz[2]}};
      if (fractions)
        for (int a = 0; a < 3; ++a) {
          if (xyz[a] < 0 || xyz[a] > 1)
            throw InputError(fmt::format("points.{} = [{}, {}, {}]: box fractions lie from 0 to 1 (points.units = \"box_fraction\")", id,
                                         xyz[0], xyz[1], xyz[2]));
          p.xyz[a] = xyz[a] * (*box)[a];
        }
      points.push_back(p);
    }
  } catch (const InputError& e) {
    throw InputError(fmt::format("{}: {}", document.path(), e.what()));
  }
  return points;
}

}  // namespace demfem
