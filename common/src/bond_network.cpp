#include "demfem/common/bond_network.hpp"

#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <tuple>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem {
namespace {

std::string strip(std::string s) {
  std::string out;
  for (char c : s)
    if (c != ' ' && c != '\t' && c != '\r') out += c;
  return out;
}

}  // namespace

void BondNetwork::validate(std::size_t spheres, const std::string& source) const {
  const auto n = static_cast<std::int64_t>(spheres);
  for (std::size_t k = 0; k < necks.size(); ++k) {
    const NeckBond& b = necks[k];
    if (b.i < 0 || b.j >= n || b.i >= b.j)
      throw InputError(fmt::format("{}: neck {} joins spheres {} and {} (needs 0 <= i < j < {})", source, k, b.i, b.j, n));
    if (!(b.area > 0) || !std::isfinite(b.area))
      throw InputError(fmt::format("{}: neck {} ({}, {}) has area {}, not a positive number", source, k, b.i, b.j, b.area));
    if (!std::isfinite(b.centroid[0] + b.centroid[1] + b.centroid[2]))
      throw InputError(fmt::format("{}: neck {} ({}, {}) has a centroid that is not finite", source, k, b.i, b.j));
    if (k > 0 && std::tie(necks[k - 1].i, necks[k - 1].j) >= std::tie(b.i, b.j))
      throw InputError(fmt::format("{}: necks are not sorted by sphere pair, or ({}, {}) is repeated", source, b.i, b.j));
  }
  for (std::size_t k = 0; k < plates.size(); ++k) {
    const PlateFace& p = plates[k];
    if (p.sphere < 0 || p.sphere >= n)
      throw InputError(fmt::format("{}: plate face {} names sphere {} of {}", source, k, p.sphere, n));
    if (!(p.area > 0) || !std::isfinite(p.area))
      throw InputError(fmt::format("{}: plate face {} (sphere {}) has area {}, not a positive number", source, k, p.sphere, p.area));
    if (!std::isfinite(p.centroid[0] + p.centroid[1]))
      throw InputError(fmt::format("{}: plate face {} (sphere {}) has a centroid that is not finite", source, k, p.sphere));
    if (k > 0 && std::make_tuple(plates[k - 1].face, plates[k - 1].sphere) >= std::make_tuple(p.face, p.sphere))
      throw InputError(fmt::format("{}: plate faces are not sorted by face and sphere, or sphere {} is repeated", source, p.sphere));
  }
}

void write_bond_network_csv(const std::string& path, const BondNetwork& network) {
  std::ofstream out(path);
  if (!out) throw InputError(fmt::format("cannot write {}", path));
  out << "kind,sphere_i,sphere_j,area,x,y,z\n";
  for (const NeckBond& b : network.necks)
    out << fmt::format("neck,{},{},{},{},{},{}\n", b.i, b.j, b.area, b.centroid[0], b.centroid[1], b.centroid[2]);
  for (const PlateFace& p : network.plates)
    out << fmt::format("{},{},,{},{},{},\n", p.face == LoadedFace::kBottom ? "bottom" : "top", p.sphere, p.area, p.centroid[0],
                       p.centroid[1]);
  if (!out) throw InputError(fmt::format("cannot write {}", path));
}

BondNetwork read_bond_network_csv(const std::string& path, std::size_t spheres) {
  std::ifstream in(path);
  if (!in) throw InputError(fmt::format("cannot open bond network {}", path));
  std::string line;
  if (!std::getline(in, line) || strip(line) != "kind,sphere_i,sphere_j,area,x,y,z")
    throw InputError(fmt::format("{}: the first line must be the header kind,sphere_i,sphere_j,area,x,y,z", path));
  BondNetwork network;
  for (std::size_t line_no = 2; std::getline(in, line); ++line_no) {
    line = strip(line);
    if (line.empty()) continue;
    std::vector<std::string> fields;
    std::stringstream split(line);
    for (std::string field; std::getline(split, field, ',');) fields.push_back(field);
    if (line.back() == ',') fields.emplace_back();
    const std::string where = fmt::format("{}:{}", path, line_no);
    if (fields.size() != 7) throw InputError(fmt::format("{}: expected 7 comma-separated fields, got {}", where, fields.size()));
    const auto integer = [&](const std::string& text, const char* what) {
      char* end = nullptr;
      const long long v = std::strtoll(text.c_str(), &end, 10);
      if (text.empty() || *end != '\0' || v < 0 || v > 2147483647LL)
        throw InputError(fmt::format("{}: {} '{}' is not a sphere number", where, what, text));
      return static_cast<std::int32_t>(v);
    };
    const auto number = [&](std::size_t f, const char* what) {
      char* end = nullptr;
      const double v = std::strtod(fields[f].c_str(), &end);
      if (fields[f].empty() || *end != '\0') throw InputError(fmt::format("{}: {} '{}' is not a number", where, what, fields[f]));
      return v;
    };
    const double area = number(3, "area"), x = number(4, "x"), y = number(5, "y");
    if (fields[0] == "neck") {
      network.necks.push_back({integer(fields[1], "sphere_i"), integer(fields[2], "sphere_j"), area, {x, y, number(6, "z")}});
    } else if (fields[0] == "bottom" || fields[0] == "top") {
      if (!fields[2].empty()) throw InputError(fmt::format("{}: a {} face names one sphere; sphere_j must be empty", where, fields[0]));
      network.plates.push_back(
          {integer(fields[1], "sphere_i"), fields[0] == "top" ? LoadedFace::kTop : LoadedFace::kBottom, area, {x, y}});
    } else {
      throw InputError(fmt::format("{}: kind '{}' is not one of neck, bottom, top", where, fields[0]));
    }
  }
  network.validate(spheres, path);
  return network;
}

}  // namespace demfem
