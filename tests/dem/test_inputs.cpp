// Bad input fails with one clear InputError (exit status 2 from `demfem dem`), never a crash or garbage.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "demfem/common/error.hpp"
#include "demfem/common/run_info.hpp"
#include "demfem/dem/compression.hpp"
#include "demfem/dem/parameters.hpp"
#include "support/scratch_dir.hpp"

namespace demfem::dem {
namespace {

namespace fs = std::filesystem;

class DemInputs : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = demfem::testing::scratch_dir();
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) const {
    const std::string path = (dir_ / name).string();
    std::ofstream(path) << text;
    return path;
  }
  /// Runs `demfem dem ARGS`, returns the exit status and leaves stderr in `message`.
  int demfem_dem(const std::string& args, std::string& message) const {
    const std::string err = (dir_ / "stderr.txt").string();
    const int status = std::system((std::string(DEMFEM_BINARY) + " dem " + args + " --quiet --out " +
                                    (dir_ / "out").string() + " > /dev/null 2> " + err)
                                       .c_str());
    std::ifstream in(err);
    message.assign(std::istreambuf_iterator<char>(in), {});
    return WEXITSTATUS(status);
  }
  fs::path dir_;
};

const char* const kTwoSpheres = "x,y,z,r\n0.5,0.5,0.5,0.5\n0.5,0.5,1.5,0.5\n";
/// The bond network of kTwoSpheres cut from a 1 x 1 x 2 voxel column: one face between the two voxels, and each
/// sphere's face on its plate.
const char* const kTwoSpheresNetwork =
    "kind,sphere_i,sphere_j,area,x,y,z\nneck,0,1,1,0.5,0.5,1\nbottom,0,,1,0.5,0.5,\ntop,1,,1,0.5,0.5,\n";

TEST_F(DemInputs, CommandRejectsBadSphereFilesWithExitStatus2) {
  const struct {
    const char* text;
    const char* says;
  } cases[] = {{"", "empty"},
               {"x,y,z,r\n", "no spheres"},
               {"x,y,z,r\n1,2,three,4\n", "malformed"},
               {"x,y,z,r\n0,0,0,-1\n", "not positive"},
               {"x,y,r\n0,0,1\n", "header"}};
  for (const auto& c : cases) {
    std::string message;
    EXPECT_EQ(demfem_dem(write("spheres.csv", c.text) + " --strain-to 0.01", message), kExitBadInput) << c.text;
    EXPECT_NE(message.find(c.says), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), message.size() - 1) << "one line: " << message;
  }
}

TEST_F(DemInputs, CommandRejectsNanParameterUnknownKeyAndOverlappingWalls) {
  const std::string spheres = write("spheres.csv", kTwoSpheres);
  std::string message;
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --set density=nan", message), kExitBadInput);
  EXPECT_NE(message.find("density is not a finite number"), std::string::npos) << message;
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --set densty=1", message), kExitBadInput);
  EXPECT_NE(message.find("unknown dem parameter 'densty'"), std::string::npos) << message;
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --set top_wall=0 --set bottom_wall=1", message), kExitBadInput);
  EXPECT_NE(message.find("walls overlap"), std::string::npos) << message;
  const std::string case_file = write("case.toml", "[dem]\nbond_young_modulus = -2e6\n");
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --case " + case_file, message), kExitBadInput);
  EXPECT_NE(message.find("bond_young_modulus must be positive"), std::string::npos) << message;
  // Issue 14 item 12: a misspelt table, coincident rows, a needless thread count.
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --case " + write("typo.toml", "[demm]\ndensity = 1\n"), message), kExitBadInput);
  EXPECT_NE(message.find("unknown table or key [demm]"), std::string::npos) << message;
  const std::string twice = write("twice.csv", "x,y,z,r\n0.5,0.5,0.5,0.5\n0.5,0.5,1.5,0.5\n0.5,0.5,0.5,0.5\n");
  EXPECT_EQ(demfem_dem(twice + " --strain-to 0.01", message), kExitBadInput);
  EXPECT_NE(message.find("spheres 0 and 2 (input rows, from 0) have the same centre"), std::string::npos) << message;
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --set record_hold=1", message), kExitBadInput);  // a number is no boolean
  EXPECT_NE(message.find("record_hold must be true or false"), std::string::npos) << message;
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --threads 0", message), kExitBadInput);
  EXPECT_NE(message.find("--threads"), std::string::npos) << message;
}

TEST_F(DemInputs, UnstableTimeStepIsRefusedOrStoppedWithNothingLeftThatReadsAsAResult) {
  // Above the stable estimate the step is refused (exit 2); a stability study may go past it
  // (time_step_beyond_estimate), and a step far beyond it blows up: exit 3, one line naming the blow-up, and no
  // frame, CSV or run.json left in the output folder (issue 18).
  const std::string spheres = write("spheres.csv", kTwoSpheres) + " --network " + write("network.csv", kTwoSpheresNetwork);
  std::string message;
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --set time_step_safety=1.5", message), kExitBadInput);
  EXPECT_NE(message.find("time_step_safety must not exceed 1"), std::string::npos) << message;
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --set time_step_beyond_estimate=true --set time_step_safety=11", message),
            kExitBadInput);
  EXPECT_NE(message.find("must not exceed 10"), std::string::npos) << message;
  EXPECT_EQ(demfem_dem(spheres + " --strain-to 0.01 --set time_step_beyond_estimate=true --set time_step_safety=9", message),
            kExitRunFailed);
  EXPECT_NE(message.find("blow-up at step"), std::string::npos) << message;
  EXPECT_EQ(message.find('\n'), message.size() - 1) << "one line: " << message;
  EXPECT_TRUE(!fs::exists(dir_ / "out") || fs::is_empty(dir_ / "out"));
}

TEST_F(DemInputs, CommandRunsAndWritesEveryOutput) {
  const std::string spheres = write("spheres.csv", kTwoSpheres) + " --network " + write("network.csv", kTwoSpheresNetwork);
  const std::string points = write("points.csv", "x,y,z\n0.5,0.5,1.7\n");
  const std::string case_file = write("case.toml", "[mesh]\nignored = 1\n[dem]\nlateral_boundary = \"walls\"\n");
  std::string message;
  ASSERT_EQ(demfem_dem(spheres + " --case " + case_file + " --strain-to 0.01 --record-strains 0.005 --points " +
                           points + " --checkpoint-every 50",
                       message),
            kExitOk)
      << message;
  const fs::path out = dir_ / "out";
  for (const char* name : {"stress_strain.csv", "points.csv", "breaks.csv", "run.json", "dem.pvd", "checkpoint.bin",
                           "frames/dem_0000.vtp", "frames/dem_0002.vtp"})
    EXPECT_TRUE(fs::exists(out / name)) << name;
  const nlohmann::json run = read_json((out / "run.json").string());
  EXPECT_EQ(run["parameters"]["lateral_boundary"], "walls");
  EXPECT_EQ(run["bonds"], 1);
  EXPECT_GT(run["time_step"].get<double>(), 0.0);
  EXPECT_TRUE(run["finished"].get<bool>());
  std::ifstream csv(out / "points.csv");
  std::string header, first;
  std::getline(csv, header);
  std::getline(csv, first);
  EXPECT_EQ(header, "point,strain,ux,uy,uz");
  EXPECT_EQ(first.rfind("0,0.005,", 0), 0u) << first;
  std::ifstream stress(out / "stress_strain.csv");
  std::getline(stress, header);
  EXPECT_EQ(header,
            "step,time,strain,stress_zz,top_force_z,bottom_force_z,kinetic_energy,elastic_energy,bonds_intact,"
            "bonds_broken,contacts,pore_closing_contacts");
  EXPECT_TRUE(run["pore_closing_contact_strain"].is_null());  // two bonded spheres form no new contact
}

TEST_F(DemInputs, CaseSuppliesParametersAndNamedControlPoints) {
  const std::string spheres = write("spheres.csv", kTwoSpheres) + " --network " + write("network.csv", kTwoSpheresNetwork);
  const std::string case_file =
      write("case.toml", "[points]\nP1 = [0.5, 0.5, 1.6]\nP2 = [0.5, 0.5, 0.4]\n[dem]\nstress_rows = 7\n");
  std::string message;
  ASSERT_EQ(demfem_dem(spheres + " --case " + case_file + " --strain-to 0.01", message), kExitOk) << message;
  std::ifstream csv(dir_ / "out" / "points.csv");
  std::string header, first, second;
  std::getline(csv, header);
  std::getline(csv, first);
  std::getline(csv, second);
  EXPECT_EQ(first.rfind("P1,0.01,", 0), 0u) << first;
  EXPECT_EQ(second.rfind("P2,0.01,", 0), 0u) << second;
  const nlohmann::json run = read_json((dir_ / "out" / "run.json").string());
  EXPECT_EQ(run["parameters"]["stress_rows"], 7);
  // --set overrides the case, and takes one assignment each (the positional after it stays the model).
  ASSERT_EQ(demfem_dem("--case " + case_file + " --set stress_rows=9 " + spheres + " --strain-to 0.01", message),
            kExitOk)
      << message;
  EXPECT_EQ(read_json((dir_ / "out" / "run.json").string())["parameters"]["stress_rows"], 9);
  // The same points as fractions of the box the case's [geometry] states.
  const std::string fractions = write("fractions.toml", "[geometry]\nsource = \"file\"\ndims = [1, 1, 2]\n[points]\nunits = \"box_fraction\"\n"
                                                        "P1 = [0.5, 0.5, 0.8]\nP2 = [0.5, 0.5, 0.2]\n");
  ASSERT_EQ(demfem_dem(spheres + " --case " + fractions + " --strain-to 0.01", message), kExitOk) << message;
  std::ifstream csv_fractions(dir_ / "out" / "points.csv");
  std::string header_fractions, first_fractions;
  std::getline(csv_fractions, header_fractions);
  std::getline(csv_fractions, first_fractions);
  EXPECT_EQ(first_fractions, first);
  const std::string no_box = write("no_box.toml", "[points]\nunits = \"box_fraction\"\nP1 = [0.5, 0.5, 0.8]\n");
  EXPECT_EQ(demfem_dem(spheres + " --case " + no_box + " --strain-to 0.01", message), kExitBadInput);
  EXPECT_NE(message.find("needs the image box"), std::string::npos) << message;
  const std::string bad = write("bad.toml", "[points]\nP1 = [0.5, 0.5]\n");
  EXPECT_EQ(demfem_dem(spheres + " --case " + bad + " --strain-to 0.01", message), kExitBadInput);
  EXPECT_NE(message.find("points.P1 needs three coordinates [x, y, z]"), std::string::npos) << message;
}

TEST(DemParameters, LibraryRejectsBadValues) {
  DemParameters p;
  EXPECT_NO_THROW(set_parameter(p, "bond_tensile_strength", "nan"));  // a number; validation refuses it
  EXPECT_THROW(p.engine.validate(), InputError);
  DemParameters q;
  EXPECT_THROW(set_parameter(q, "stiffness_length", "diameter"), InputError);
  EXPECT_THROW(set_parameter(q, "density", "\"heavy\""), InputError);
  EXPECT_THROW(apply_overrides(q, {"density"}), InputError);
  set_parameter(q, "stiffness_length", "radius_sum");
  EXPECT_EQ(q.engine.stiffness_length, StiffnessLength::kRadiusSum);
  set_parameter(q, "normal_damping_ratio", "0.25");
  EXPECT_EQ(q.engine.contact.of<LinearContactLaw>().normal_damping_ratio, 0.25);
  EXPECT_EQ(q.engine.bonded_linear.normal_damping_ratio, 0.25);
}

TEST_F(DemInputs, PlatesAndPoreClosingRatioComeFromTheCaseAndAreChecked) {
  DemParameters defaults;
  EXPECT_EQ(defaults.compression.plates, Plates::kRoller);
  EXPECT_EQ(defaults.compression.pore_closing_ratio, 3.0);
  DemParameters p;
  load_case_parameters(p, write("case.toml", "[dem]\nplates = \"clamped\"\npore_closing_ratio = 5\n"));
  EXPECT_EQ(p.compression.plates, Plates::kClamped);
  EXPECT_EQ(p.compression.pore_closing_ratio, 5.0);
  EXPECT_EQ(to_json(p)["plates"], "clamped");
  EXPECT_EQ(to_json(p)["pore_closing_ratio"], 5.0);
  set_parameter(p, "plates", "roller");  // a bare word, as --set plates=roller
  EXPECT_EQ(p.compression.plates, Plates::kRoller);
  EXPECT_THROW(set_parameter(p, "plates", "glued"), InputError);
  for (const char* bad : {"1", "0.5", "-3", "nan", "inf"}) {
    DemParameters q;
    set_parameter(q, "pore_closing_ratio", bad);
    EXPECT_THROW(q.compression.validate(), InputError) << bad;
  }
  DemParameters barely_above;
  set_parameter(barely_above, "pore_closing_ratio", "1.001");
  EXPECT_NO_THROW(barely_above.compression.validate());
  std::string message;
  EXPECT_EQ(demfem_dem(write("spheres.csv", kTwoSpheres) + " --strain-to 0.01 --set pore_closing_ratio=1", message),
            kExitBadInput);
  EXPECT_NE(message.find("pore_closing_ratio must be a finite number above 1"), std::string::npos) << message;
}

TEST(DemSystemInputs, RejectsNegativeRadiusAndWallsThatOverlap) {
  EngineParams p;
  EXPECT_THROW(DemSystem(p, {{0, 0, 0, -1}}), InputError);
  EXPECT_THROW(DemSystem(p, {}), InputError);
  DemSystem s(p, {{0, 0, 0, 1}});
  s.add_wall({{0, 0, -2}, {0, 0, 1}, {}});
  EXPECT_THROW(s.add_wall({{0, 0, -3}, {0, 0, -1}, {}}), InputError);  // faces the first from below it
  EXPECT_THROW(s.add_wall({{0, 0, 0.5}, {0, 0, 1}, {}}), InputError);  // sphere centre behind the wall
}

}  // namespace
}  // namespace demfem::dem
