// --quick and --set act on the case document itself; the resolved file is what every module reads.
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <toml++/toml.h>

#include "demfem/common/error.hpp"
#include "demfem/validation/case.hpp"
#include "demfem/validation/resolved_case.hpp"
#include "support/scratch_dir.hpp"

namespace fs = std::filesystem;
using namespace demfem;
using namespace demfem::validation;

namespace {

fs::path dir() {
  return demfem::testing::scratch_dir();
}

}  // namespace

TEST(ResolvedCase, QuickThenSetOverridesAndPathsBecomeAbsolute) {
  const std::string out = (dir() / "sandstone.resolved.toml").string();
  write_resolved_case(std::string(DEMFEM_CASES_DIR) + "/sandstone.toml", true,
                      {"spheres.eps=0.5", "loading.strains=[0, 0.01]", "loading.boundary=clamped", "dem.new_table_key=1"}, out);
  const Case c = [&] {
    // dem.* is checked by the DEM module, not here: load_case accepts any [dem] table.
    return load_case(out);
  }();
  EXPECT_EQ(c.spheres.eps, 0.5);
  EXPECT_EQ(c.loading.strains, (std::vector<double>{0, 0.01}));
  EXPECT_EQ(c.loading.boundary, "clamped");
  EXPECT_TRUE(fs::path(c.geometry.path).is_absolute());
  EXPECT_TRUE(fs::exists(c.geometry.path));
}

TEST(ResolvedCase, RelativePathsClimbFromWhereTheFileReallyIs) {
  // A shipped case is read through build/share/demfem/cases, a link to the sources: "../" in its paths must
  // climb from the sources (a study's rocks: cases/studies/../../../shared), as must a study's [rocks.NAME] path.
  const fs::path real = dir() / "sources" / "cases";
  fs::create_directories(real);
  std::ofstream(real / "s.toml") << "[geometry]\nsource = \"file\"\npath = \"../rock.raw\"\n[rocks.a]\npath = \"../rock.raw\"\n";
  fs::create_directories(dir() / "build" / "share");
  fs::create_directory_symlink(real, dir() / "build" / "share" / "cases");
  const std::string out = (dir() / "s.resolved.toml").string();
  write_resolved_case((dir() / "build" / "share" / "cases" / "s.toml").string(), false, {}, out);
  const toml::table resolved = toml::parse_file(out);
  const std::string expected = fs::weakly_canonical(dir() / "sources" / "rock.raw").string();
  EXPECT_EQ(resolved["geometry"]["path"].value<std::string>(), expected);
  EXPECT_EQ(resolved["rocks"]["a"]["path"].value<std::string>(), expected);
}

TEST(ResolvedCase, QuickTableMergesOnlyWithQuick) {
  const fs::path src = dir() / "q.toml";
  std::ofstream(src) << "[geometry]\nsource = \"generator\"\nlattice = \"fcc\"\nsize = 40\n"
                        "[spheres]\neps = 0.9\n[quick]\nspheres.eps = 0.3\n\"loading.strains\" = [0, 0.02]\n";
  const std::string out = (dir() / "q.resolved.toml").string();
  write_resolved_case(src.string(), false, {}, out);
  EXPECT_EQ(load_case(out).spheres.eps, 0.9);
  write_resolved_case(src.string(), true, {}, out);
  const Case quick = load_case(out);
  EXPECT_EQ(quick.spheres.eps, 0.3);
  EXPECT_EQ(quick.loading.strains, (std::vector<double>{0, 0.02}));
}

TEST(ResolvedCase, TablesUnderDottedKeysMergeWhereTheyNameAndAnInlineTableReplacesATable) {
  const fs::path src = dir() / "t.toml";
  std::ofstream(src) << "[spheres]\neps = [0.5, 1.0]\nreference = { eps = 0.5 }\n"
                        "[quick]\n\"spheres.reference\" = { eps = 1.0 }\n\"spheres.limits.upper\" = { r = 4 }\n";
  const std::string out = (dir() / "t.resolved.toml").string();
  write_resolved_case(src.string(), true, {}, out);
  toml::table resolved = toml::parse_file(out);
  EXPECT_EQ(resolved["spheres"]["reference"]["eps"].value<double>(), 1.0);
  EXPECT_EQ(resolved["spheres"]["limits"]["upper"]["r"].value<double>(), 4.0);
  EXPECT_FALSE(resolved.contains("spheres.reference"));
  write_resolved_case(src.string(), false, {"spheres.reference={eps=1.0}"}, out);
  resolved = toml::parse_file(out);
  EXPECT_EQ(resolved["spheres"]["reference"]["eps"].value<double>(), 1.0);
  EXPECT_THROW(write_resolved_case(src.string(), false, {"spheres.reference=1.0"}, out), InputError);  // a value for a table
}

TEST(ResolvedCase, MalformedAssignmentsAreRefused) {
  const std::string src = std::string(DEMFEM_CASES_DIR) + "/fcc.toml";
  const std::string out = (dir() / "bad.toml").string();
  EXPECT_THROW(write_resolved_case(src, false, {"spheres.eps"}, out), InputError);
  EXPECT_THROW(write_resolved_case(src, false, {"=3"}, out), InputError);
  EXPECT_THROW(write_resolved_case(src, false, {"spheres=3"}, out), InputError);        // replaces a table
  EXPECT_THROW(write_resolved_case(src, false, {"name.x=3"}, out), InputError);         // name is a value
  EXPECT_THROW(write_resolved_case("/nonexistent.toml", false, {}, out), InputError);
  write_resolved_case(src, false, {"spheres.epsilon=0.5"}, out);  // written, but load_case names the key
  EXPECT_THROW(load_case(out), InputError);
}
