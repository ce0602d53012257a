#include "demfem/properties/measure.hpp"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "demfem/common/data_files.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/vtk_writer.hpp"
#include "demfem/properties/descriptors.hpp"

namespace demfem::properties {
namespace {

/// The LBM field for ParaView (PREFIX.vti: velocity, speed, flowing) and its middle z section as long-form CSV
/// with the PNG drawn from it.
void write_velocity_field(const std::string& prefix, const meshing::VoxelImage& image, const std::vector<double>& velocity) {
  const std::size_t n = image.size();
  vtk::Array u{"velocity", 3, velocity}, speed{"speed", 1, std::vector<double>(n)}, flowing{"flowing", 1, std::vector<double>(n)};
  for (std::size_t v = 0; v < n; ++v) {
    speed.values[v] = std::hypot(velocity[3 * v], velocity[3 * v + 1], velocity[3 * v + 2]);
    flowing.values[v] = speed.values[v] > 0 ? 1 : 0;
  }
  vtk::write_vti(prefix + ".vti", image.dims, {u, speed, flowing});
  std::ofstream csv(prefix + "_section.csv");
  csv << "x,y,z,flowing,u_x,u_y,u_z,speed\n";
  const std::int64_t z = image.nz() / 2;
  for (std::int64_t y = 0; y < image.ny(); ++y)
    for (std::int64_t x = 0; x < image.nx(); ++x) {
      const std::size_t v = image.index(x, y, z);
      csv << fmt::format("{},{},{},{},{:.9g},{:.9g},{:.9g},{:.9g}\n", x, y, z, flowing.values[v], velocity[3 * v],
                         velocity[3 * v + 1], velocity[3 * v + 2], speed.values[v]);
    }
  if (!csv) throw InputError(fmt::format("cannot write {}_section.csv", prefix));
  csv.close();
  draw_plot("plot_velocity_section.py", {prefix});
}

}  // namespace

const std::vector<std::string>& property_names() {
  static const std::vector<std::string> names = {"porosity",   "specific_surface_area", "characteristic_lengths",
                                                 "lacunarity", "fractal_dimension",     "succolarity",
                                                 "permeability"};
  return names;
}

const std::vector<std::string>& scalar_property_keys() {
  static const std::vector<std::string> keys = {"porosity",           "specific_surface_area", "characteristic_length_1",
                                                "characteristic_length_2", "lacunarity",    "fractal_dimension",
                                                "succolarity",        "permeability_voxel2",   "tortuosity"};
  return keys;
}

std::set<std::string> parse_property_list(const std::string& list, const std::string& where) {
  std::set<std::string> names;
  for (std::size_t start = 0; !list.empty() && start <= list.size();) {
    const std::size_t comma = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, comma - start);
    if (std::find(property_names().begin(), property_names().end(), name) == property_names().end())
      throw InputError(fmt::format("{}: '{}' is not one of {}", where, name, fmt::join(property_names(), ", ")));
    names.insert(name);
    start = comma + 1;
  }
  return names;
}

nlohmann::json measure_properties(const meshing::VoxelImage& image, const MeasureOptions& options) {
  const std::set<std::string>& only = options.only;
  const std::size_t correlation_range = options.correlation_range;
  LbmOptions lbm = options.lbm;
  lbm.keep_velocity = !options.field_prefix.empty();
  const std::string& field_prefix = options.field_prefix;
  const auto wanted = [&](const std::string& name) { return only.empty() || only.count(name) > 0; };
  nlohmann::json j;
  if (wanted("porosity"))
    j["porosity"] = {{"value", porosity(image)}, {"units", "1"}, {"definition", "pore voxels / all voxels"}};
  if (wanted("specific_surface_area")) {
    const double faces = specific_surface_area(image);
    j["specific_surface_area"] = {{"value", faces},
                                  {"isotropic_estimate", 2.0 / 3.0 * faces},
                                  {"units", "1/voxel"},
                                  {"definition", "pore-solid voxel faces / all voxels; isotropic_estimate = 2/3 of it"}};
  }
  if (wanted("characteristic_lengths")) {
    const std::vector<double> s2 = two_point_correlation(image, correlation_range);
    const CharacteristicLengths l = characteristic_lengths(s2);
    j["characteristic_length_1"] = {{"value", l.first}, {"units", "voxel"},
                                    {"definition", "integral of S2(r) - phi^2 from 0 to its first zero"}};
    j["characteristic_length_2"] = {{"value", l.second}, {"units", "voxel"},
                                    {"definition", "(integral of (S2(r) - phi^2) r from 0 to its first zero)^(1/2)"}};
    j["two_point_correlation"] = {{"r", nlohmann::json::array()}, {"s2", s2}, {"zero_crossing", l.zero_crossing},
                                  {"definition", "P(x and x + r e_a both pore), axes x, y, z averaged, non-periodic"}};
    for (std::size_t r = 0; r < s2.size(); ++r) j["two_point_correlation"]["r"].push_back(r);
  }
  if (wanted("lacunarity")) {
    nlohmann::json curve = nlohmann::json::array();
    const std::vector<Lacunarity> sides = lacunarity(image, std::vector<std::size_t>{1, 2, 4, 8, 16});
    for (const Lacunarity& l : sides) curve.push_back({{"box", l.box}, {"lacunarity", l.value}, {"normalised", l.normalised}});
    const Lacunarity& at4 = sides[2];
    j["lacunarity"] = {{"value", at4.normalised},
                       {"box", 4},
                       {"gliding_box", at4.value},
                       {"curve", curve},
                       {"units", "1"},
                       {"definition", "gliding box <M^2>/<M>^2 of the pore voxels M in a box; value = (that - 1) phi / (1 - phi)"}};
  }
  if (wanted("fractal_dimension")) {
    const FractalDimension d = fractal_dimension(image, options.fractal_sides);
    j["fractal_dimension"] = {{"value", d.value}, {"box_sides", d.sides}, {"boxes", d.boxes}, {"units", "1"},
                              {"definition", "least-squares slope of ln N(s) against ln 1/s, N(s) = tiled boxes holding both phases"}};
  }
  if (wanted("succolarity")) {
    const Succolarity s = succolarity(image, 5);
    j["succolarity"] = {{"value", s.value}, {"box", s.box}, {"wet_porosity", s.wet_porosity}, {"units", "1"},
                        {"definition", "flood from the x = 0 face; sum over boxes of wet fraction x depth / sum of depths"}};
  }
  if (wanted("permeability")) {
    const bool progress = options.progress;
    const PermeabilityResult k = lbm_permeability(
        image, lbm,
        [progress](std::size_t step, double value) {
          if (progress && step % 1000 == 0) std::cout << fmt::format("lbm: step {}, k = {:.6g} voxel^2\n", step, value) << std::flush;
        },
        options.lbm_start, options.lbm_end);
    const bool percolates = k.percolating_porosity > 0;
    if (!field_prefix.empty() && percolates) write_velocity_field(field_prefix, image, k.velocity);
    if (!percolates && progress)
      std::cout << "lbm: no pore path joins the x = 0 and x = " << image.nx() - 1
                << " faces: permeability 0, tortuosity undefined\n";
    const double dx = image.voxel_size_m;
    j["permeability_voxel2"] = {{"value", k.permeability}, {"units", "voxel^2"},
                                {"definition", "nu <u_x> / g, <> over every voxel (solid 0); D3Q19 TRT LBM, body force along x, "
                                               "periodic x, bounce-back walls on the other faces"}};
    j["permeability_m2"] = {{"value", dx > 0 ? nlohmann::json(k.permeability * dx * dx) : nlohmann::json(nullptr)},
                            {"units", "m^2"},
                            {"definition", dx > 0 ? "permeability_voxel2 x voxel_size^2" : "needs the voxel size (--voxel-size)"}};
    j["tortuosity"] = {{"value", std::isfinite(k.tortuosity) ? nlohmann::json(k.tortuosity) : nlohmann::json(nullptr)},
                       {"units", "1"},
                       {"definition", "<|u|> / <u_x> over the pore space (Duda, Koza & Matyka 2011), from the LBM field"}};
    j["lbm"] = {{"percolates", percolates},
                {"tau", k.tau},
                {"tau_choice", lbm.tau > 0 ? "given" : "balanced: nu = (2 c_s / sqrt 5) r_h^2 / L_x, tau held to 0.55-1"},
                {"magic_parameter", 3.0 / 16.0},
                {"force", lbm.force},
                {"tolerance", lbm.tolerance},
                {"flux_tolerance", lbm.flux_tolerance},
                {"check_every", lbm.check_every},
                {"precision", lbm.single_precision ? "single" : "double"},
                {"side_faces", lbm.periodic_sides ? "periodic" : "bounce-back walls"},
                {"solid_walls", lbm.wall_spheres.empty()
                                    ? std::string("halfway bounce-back")
                                    : fmt::format("interpolated bounce-back (Bouzidi, Firdaouss & Lallemand 2001) at the surfaces of {} "
                                                  "spheres; halfway where no fluid cell lies behind a link with q < 1/2",
                                                  lbm.wall_spheres.size())},
                {"interpolated_links", k.interpolated_links},
                {"steps", k.steps},
                {"warm_started_cells", k.warm_started},
                {"converged", k.converged},
                {"relative_change", k.relative_change},
                {"flux_nonuniformity", k.flux_nonuniformity},
                {"percolating_porosity", k.percolating_porosity},
                {"seconds", k.seconds},
                {"mflups", k.mflups},
                {"bytes_per_update", k.bytes_per_update},
                {"attained_gb_per_s", k.mflups * k.bytes_per_update / 1e3},
                {"bytes_per_cell", k.bytes_per_cell},
                {"note", "pore voxels not joined to both x faces carry no flow and are left out"}};
    if (!field_prefix.empty() && percolates)
      j["lbm"]["field"] = {{"vti", field_prefix + ".vti"}, {"section_csv", field_prefix + "_section.csv"},
                           {"section_png", field_prefix + "_section.png"}, {"section_z", image.nz() / 2}};
  }
  return j;
}

}  // namespace demfem::properties
