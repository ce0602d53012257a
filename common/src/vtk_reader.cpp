#include "demfem/common/vtk_reader.hpp"

#include <cstdint>
#include <cstring>
#include <fstream>
#include <iterator>
#include <regex>
#include <stdexcept>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem::vtk {
namespace {

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(fmt::format("{}: cannot open", path));
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

std::string attribute(const std::string& tag, const std::string& name, const std::string& path) {
  const std::regex pattern(name + R"(=\"([^\"]*)\")");
  std::smatch match;
  if (!std::regex_search(tag, match, pattern)) throw InputError(fmt::format("{}: '{}' has no {}", path, tag, name));
  return match[1];
}

/// The Float64 array a DataArray tag refers to in the appended block starting at `data`.
std::vector<double> appended_array(const std::string& file, std::size_t data, const std::string& tag, std::size_t values,
                                   const std::string& path) {
  if (attribute(tag, "type", path) != "Float64" || attribute(tag, "format", path) != "appended")
    throw InputError(fmt::format("{}: array '{}' is not appended Float64 (not a frame this suite wrote)", path,
                                 attribute(tag, "Name", path)));
  const std::size_t at = data + std::stoull(attribute(tag, "offset", path));
  std::uint64_t bytes = 0;
  if (at + sizeof bytes > file.size()) throw InputError(fmt::format("{}: truncated (array '{}')", path, attribute(tag, "Name", path)));
  std::memcpy(&bytes, file.data() + at, sizeof bytes);
  if (bytes != values * sizeof(double) || at + sizeof bytes + bytes > file.size())
    throw InputError(fmt::format("{}: array '{}' holds {} bytes, expected {} (truncated or damaged)", path,
                                 attribute(tag, "Name", path), bytes, values * sizeof(double)));
  std::vector<double> v(values);
  std::memcpy(v.data(), file.data() + at + sizeof bytes, bytes);
  return v;
}

}  // namespace

PolyData read_vtp_points(const std::string& path) try {
  const std::string file = read_all(path);
  const std::size_t appended = file.find("<AppendedData encoding=\"raw\">");
  const std::size_t piece = file.find("<Piece ");
  if (file.find("<VTKFile type=\"PolyData\"") != std::string::npos && file.find("</VTKFile>") == std::string::npos)
    throw InputError(fmt::format("{}: truncated (the file ends before its closing tag)", path));
  if (file.find("<VTKFile type=\"PolyData\"") == std::string::npos || appended == std::string::npos || piece == std::string::npos ||
      file.find("header_type=\"UInt64\"") == std::string::npos)
    throw InputError(fmt::format("{}: not a PolyData file with raw appended data and UInt64 headers", path));
  const std::size_t data = file.find('_', appended) + 1;  // the appended block starts after the underscore
  const std::string header = file.substr(0, appended);
  const std::size_t points = std::stoull(attribute(header.substr(piece, header.find('>', piece) - piece), "NumberOfPoints", path));
  PolyData poly;
  const std::regex array_tag(R"(<DataArray [^>]*>)");
  const auto section = [&](const std::string& open, const std::string& close) {
    const std::size_t a = header.find(open), b = header.find(close);
    if (a == std::string::npos || b == std::string::npos) throw InputError(fmt::format("{}: no {} section", path, open));
    return header.substr(a, b - a);
  };
  const std::string point_section = section("<Points>", "</Points>");
  std::smatch match;
  if (!std::regex_search(point_section, match, array_tag)) throw InputError(fmt::format("{}: no point coordinates", path));
  poly.points = appended_array(file, data, match[0], 3 * points, path);
  const std::string data_section = section("<PointData>", "</PointData>");
  for (auto it = std::sregex_iterator(data_section.begin(), data_section.end(), array_tag); it != std::sregex_iterator(); ++it) {
    const std::string tag = (*it)[0];
    const int components = std::stoi(attribute(tag, "NumberOfComponents", path));
    poly.point_data.push_back({attribute(tag, "Name", path), components,
                               appended_array(file, data, tag, points * std::size_t(components), path)});
  }
  return poly;
} catch (const std::logic_error&) {  // a number attribute that does not parse
  throw InputError(fmt::format("{}: damaged (an attribute that is not a number)", path));
}

std::vector<std::pair<double, std::string>> read_pvd(const std::string& path) try {
  const std::string file = read_all(path);
  std::vector<std::pair<double, std::string>> frames;
  const std::regex dataset(R"(<DataSet [^>]*>)");
  for (auto it = std::sregex_iterator(file.begin(), file.end(), dataset); it != std::sregex_iterator(); ++it) {
    const std::string tag = (*it)[0];
    frames.emplace_back(std::stod(attribute(tag, "timestep", path)), attribute(tag, "file", path));
  }
  if (frames.empty()) throw InputError(fmt::format("{}: a collection without data sets", path));
  return frames;
} catch (const std::logic_error&) {
  throw InputError(fmt::format("{}: damaged (a time step that is not a number)", path));
}

}  // namespace demfem::vtk
