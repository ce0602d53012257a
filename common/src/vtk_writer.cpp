#include "demfem/common/vtk_writer.hpp"

#include <fstream>
#include <sstream>

#include <fmt/format.h>

#include "demfem/common/error.hpp"

namespace demfem::vtk {
namespace {

/// Collects appended binary blocks and the XML that refers to them by offset.
class AppendedWriter {
 public:
  std::string data_array(const std::string& type, const std::string& name, int components, const void* bytes,
                         std::uint64_t size) {
    std::string xml = fmt::format(
        R"(<DataArray type="{}" Name="{}" NumberOfComponents="{}" format="appended" offset="{}"/>)", type, name,
        components, blob_.size());
    blob_.append(reinterpret_cast<const char*>(&size), sizeof size);
    blob_.append(static_cast<const char*>(bytes), size);
    return xml + "\n";
  }
  std::string floats(const std::string& name, int components, const std::vector<double>& v) {
    return data_array("Float64", name, components, v.data(), v.size() * sizeof(double));
  }
  std::string ints(const std::string& name, const std::vector<std::int64_t>& v) {
    return data_array("Int64", name, 1, v.data(), v.size() * sizeof(std::int64_t));
  }
  std::string bytes(const std::string& name, const std::vector<std::uint8_t>& v) {
    return data_array("UInt8", name, 1, v.data(), v.size());
  }
  const std::string& blob() const { return blob_; }

 private:
  std::string blob_;
};

std::string arrays_xml(AppendedWriter& w, const std::vector<Array>& arrays, std::size_t tuples,
                       const std::string& where) {
  std::string xml;
  for (const Array& a : arrays) {
    if (a.components < 1 || a.values.size() != tuples * static_cast<std::size_t>(a.components))
      throw InputError(fmt::format("VTK {} array '{}' has {} values, expected {} x {}", where, a.name,
                                   a.values.size(), tuples, a.components));
    xml += w.floats(a.name, a.components, a.values);
  }
  return xml;
}

void check_points(const std::vector<double>& points) {
  if (points.size() % 3 != 0) throw InputError("VTK point array length is not a multiple of 3");
}

void write_file(const std::string& path, const std::string& type, const std::string& body, const std::string& blob) {
  std::ofstream out(path, std::ios::binary);
  if (!out) throw InputError(fmt::format("cannot write {}", path));
  out << R"(<?xml version="1.0"?>)" << "\n"
      << fmt::format(R"(<VTKFile type="{}" version="1.0" byte_order="LittleEndian" header_type="UInt64">)", type)
      << "\n"
      << body << R"(<AppendedData encoding="raw">)" << "\n_";
  out.write(blob.data(), static_cast<std::streamsize>(blob.size()));
  out << "\n</AppendedData>\n</VTKFile>\n";
  if (!out) throw InputError(fmt::format("cannot write {}", path));
}

}  // namespace

void write_vtp(const std::string& path, const PolyData& data) {
  check_points(data.points);
  const std::size_t n_points = data.points.size() / 3;
  const std::size_t n_lines = data.lines.size();
  AppendedWriter w;
  std::ostringstream body;
  body << "<PolyData>\n"
       << fmt::format(R"(<Piece NumberOfPoints="{}" NumberOfVerts="0" NumberOfLines="{}" NumberOfStrips="0" NumberOfPolys="0">)",
                      n_points, n_lines)
       << "\n<Points>\n" << w.floats("Points", 3, data.points) << "</Points>\n";
  body << "<PointData>\n" << arrays_xml(w, data.point_data, n_points, "point") << "</PointData>\n";
  std::vector<std::int64_t> connectivity, offsets;
  connectivity.reserve(2 * n_lines);
  offsets.reserve(n_lines);
  for (const auto& [a, b] : data.lines) {
    if (a < 0 || b < 0 || static_cast<std::size_t>(a) >= n_points || static_cast<std::size_t>(b) >= n_points)
      throw InputError("VTK line refers to a point that does not exist");
    connectivity.push_back(a);
    connectivity.push_back(b);
    offsets.push_back(static_cast<std::int64_t>(connectivity.size()));
  }
  body << "<Lines>\n" << w.ints("connectivity", connectivity) << w.ints("offsets", offsets) << "</Lines>\n";
  body << "<CellData>\n" << arrays_xml(w, data.line_data, n_lines, "line") << "</CellData>\n";
  body << "</Piece>\n</PolyData>\n";
  write_file(path, "PolyData", body.str(), w.blob());
}

void write_vtu(const std::string& path, const UnstructuredGrid& grid) {
  check_points(grid.points);
  const std::size_t n_points = grid.points.size() / 3;
  const std::size_t n_cells = grid.types.size();
  if (grid.offsets.size() != n_cells) throw InputError("VTK grid has offsets and types of different lengths");
  if (n_cells > 0 && static_cast<std::size_t>(grid.offsets.back()) != grid.connectivity.size())
    throw InputError("VTK grid offsets do not end at the connectivity length");
  AppendedWriter w;
  std::ostringstream body;
  body << "<UnstructuredGrid>\n"
       << fmt::format(R"(<Piece NumberOfPoints="{}" NumberOfCells="{}">)", n_points, n_cells) << "\n<Points>\n"
       << w.floats("Points", 3, grid.points) << "</Points>\n"
       << "<Cells>\n"
       << w.ints("connectivity", grid.connectivity) << w.ints("offsets", grid.offsets) << w.bytes("types", grid.types)
       << "</Cells>\n"
       << "<PointData>\n" << arrays_xml(w, grid.point_data, n_points, "point") << "</PointData>\n"
       << "<CellData>\n" << arrays_xml(w, grid.cell_data, n_cells, "cell") << "</CellData>\n"
       << "</Piece>\n</UnstructuredGrid>\n";
  write_file(path, "UnstructuredGrid", body.str(), w.blob());
}

void write_vti(const std::string& path, const std::array<std::int64_t, 3>& dims, const std::vector<Array>& cell_data) {
  AppendedWriter w;
  const std::string extent = fmt::format("0 {} 0 {} 0 {}", dims[0], dims[1], dims[2]);
  std::ostringstream body;
  body << fmt::format(R"(<ImageData WholeExtent="{}" Origin="0 0 0" Spacing="1 1 1">)", extent) << "\n"
       << fmt::format(R"(<Piece Extent="{}">)", extent) << "\n<CellData>\n"
       << arrays_xml(w, cell_data, std::size_t(dims[0] * dims[1] * dims[2]), "cell") << "</CellData>\n</Piece>\n</ImageData>\n";
  write_file(path, "ImageData", body.str(), w.blob());
}

void write_pvd(const std::string& path, const std::vector<std::pair<double, std::string>>& frames) {
  std::ofstream out(path);
  if (!out) throw InputError(fmt::format("cannot write {}", path));
  out << "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n";
  for (const auto& [time, file] : frames)
    out << fmt::format("<DataSet timestep=\"{:.9g}\" part=\"0\" file=\"{}\"/>\n", time, file);
  out << "</Collection>\n</VTKFile>\n";
  if (!out) throw InputError(fmt::format("cannot write {}", path));
}

}  // namespace demfem::vtk
