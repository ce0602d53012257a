// A seeded mutation loop over every reader of user files (issue 14): valid inputs of each format are
// mutated (bytes changed, cut, repeated, numbers replaced by extreme values) and read again. A reader must
// either accept the input or throw InputError; any other exception fails the test, and a crash kills it.
// The seed and the iteration are in every failure message, so a finding is reproduced by the same loop.
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "demfem/common/bond_network.hpp"
#include "demfem/common/error.hpp"
#include "demfem/common/sphere_csv.hpp"
#include "demfem/dem/parameters.hpp"
#include "demfem/meshing/image.hpp"
#include "demfem/validation/case.hpp"
#include "support/scratch_dir.hpp"

namespace demfem {
namespace {

namespace fs = std::filesystem;

/// The loop's seed and length: fixed in ctest (a short run), DEMFEM_FUZZ_SEED and DEMFEM_FUZZ_MUTATIONS for
/// the long sanitizer runs of bench/fuzz.sh.
std::uint64_t env_or(const char* name, std::uint64_t fallback) {
  const char* value = std::getenv(name);
  return value ? std::stoull(value) : fallback;
}
const std::uint64_t kSeed = env_or("DEMFEM_FUZZ_SEED", 20261218);
const int kMutationsPerFormat = int(env_or("DEMFEM_FUZZ_MUTATIONS", 400));

fs::path scratch() {
  return demfem::testing::scratch_dir();
}

void write_file(const fs::path& path, const std::string& bytes) { std::ofstream(path, std::ios::binary) << bytes; }

/// One to four random edits of `text`: a byte set to any value, a run deleted, a run repeated, the tail cut,
/// or a number replaced by one of the values that break naive parsers.
std::string mutate(std::string text, std::mt19937_64& rng) {
  static const char* const kNumbers[] = {"-1", "0", "nan", "inf", "1e308", "-1e308", "99999999999999999999",
                                         "4294967297", "1e30", "2.5", "-0"};
  const auto pick = [&](std::size_t n) { return n == 0 ? std::size_t{0} : std::size_t(rng() % n); };
  const int edits = 1 + int(rng() % 4);
  for (int e = 0; e < edits && !text.empty(); ++e) {
    const std::size_t at = pick(text.size());
    switch (rng() % 5) {
      case 0: text[at] = char(rng() & 0xff); break;
      case 1: text.erase(at, 1 + pick(16)); break;
      case 2: text.insert(at, text.substr(at, 1 + pick(32))); break;
      case 3: text.resize(at); break;
      default: {
        const std::size_t digit = text.find_first_of("0123456789", at);
        if (digit == std::string::npos) break;
        const std::size_t end = text.find_first_not_of("0123456789.e-", digit);
        text.replace(digit, (end == std::string::npos ? text.size() : end) - digit, kNumbers[pick(std::size(kNumbers))]);
      }
    }
  }
  return text;
}

/// Mutates `valid` kMutationsPerFormat times into `file` and reads it with `read` each time.
void fuzz(const std::string& format, const std::string& valid, const fs::path& file, const std::function<void()>& read,
          std::uint64_t salt) {
  write_file(file, valid);
  ASSERT_NO_THROW(read()) << format << ": the unmutated input must read";
  std::mt19937_64 rng(kSeed ^ salt);
  int accepted = 0, refused = 0;
  for (int k = 0; k < kMutationsPerFormat; ++k) {
    write_file(file, mutate(valid, rng));
    try {
      read();
      ++accepted;
    } catch (const InputError&) {
      ++refused;
    } catch (const std::exception& e) {
      ADD_FAILURE() << format << " mutation " << k << " (seed " << kSeed << "): " << typeid(e).name() << ": " << e.what();
    }
  }
  EXPECT_GT(refused, 0) << format << ": no mutation was refused, so the loop tested nothing";
  std::cout << format << ": " << accepted << " accepted, " << refused << " refused\n";
}

std::string raw_cube() {
  std::string bytes(8 * 8 * 8, '\1');
  for (std::size_t k = 0; k < bytes.size(); k += 3) bytes[k] = '\0';
  for (int z = 0; z < 8; ++z) bytes[std::size_t(z * 64 + 27)] = '\1';  // a column joins the two faces
  return bytes;
}

TEST(Fuzz, ImageReadersRefuseOrAcceptButNeverMisbehave) {
  const fs::path dir = scratch();
  meshing::ReadOptions options;
  options.dims = meshing::Dims{8, 8, 8};
  options.allow_no_solid = true;
  fuzz("raw", raw_cube(), dir / "cube.raw", [&] { meshing::read_image((dir / "cube.raw").string(), options); }, 1);

  write_file(dir / "data.raw", raw_cube());
  const std::string mhd = "ObjectType = Image\nNDims = 3\nDimSize = 8 8 8\nElementSpacing = 2e-6 2e-6 2e-6\n"
                          "ElementType = MET_UCHAR\nHeaderSize = 0\nElementDataFile = data.raw\n";
  meshing::ReadOptions headed;
  headed.allow_no_solid = true;
  fuzz("mhd", mhd, dir / "cube.mhd", [&] { meshing::read_image((dir / "cube.mhd").string(), headed); }, 2);

  std::string header = "{'descr': '|u1', 'fortran_order': False, 'shape': (8, 8, 8), }";
  while ((10 + header.size() + 1) % 64 != 0) header += ' ';
  header += '\n';
  std::string npy = std::string("\x93NUMPY\x01\x00", 8);
  npy += char(header.size() & 0xff);
  npy += char(header.size() >> 8);
  npy += header + raw_cube();
  fuzz("npy", npy, dir / "cube.npy", [&] { meshing::read_image((dir / "cube.npy").string(), headed); }, 3);
}

TEST(Fuzz, SphereAndNetworkCsvReadersRefuseOrAcceptButNeverMisbehave) {
  const fs::path dir = scratch();
  fuzz("spheres csv", "x,y,z,r\n0.5,0.5,0.5,0.5\n0.5,0.5,1.5,0.5\n1.5,0.5,1.0,0.75\n", dir / "s.csv",
       [&] { read_spheres_csv((dir / "s.csv").string()); }, 4);
  fuzz("network csv", "kind,sphere_i,sphere_j,area,x,y,z\nneck,0,1,1,0.5,0.5,1\nneck,1,2,0.5,1,0.5,1.2\nbottom,0,,1,0.5,0.5,\ntop,1,,1,0.5,0.5,\n",
       dir / "n.csv", [&] { read_bond_network_csv((dir / "n.csv").string(), 3); }, 5);
}

TEST(Fuzz, CaseReadersRefuseOrAcceptButNeverMisbehave) {
  const fs::path dir = scratch();
  const std::string text =
      "name = \"fuzz\"\n[geometry]\nsource = \"generator\"\nlattice = \"bcc\"\nsize = 40\n"
      "[spheres]\neps = 1.0\nr_max = 6.5\nr_min = 2\n[points]\nP1 = [30, 30, 30]\nP2 = [10, 30, 10]\n"
      "[loading]\nstrains = [0, 0.01, 0.02]\nboundary = \"roller\"\n[tolerances]\npre_contact_rel_rms_uz = 0.1\n"
      "[crops]\ncount = 2\nsize = 20\nseed = 3\n[dem]\nbond_young_modulus = 2e6\nlocal_damping = 0.7\n";
  fuzz("case (validation)", text, dir / "case.toml", [&] { validation::load_case((dir / "case.toml").string()); }, 6);
  fuzz("case (dem)", text, dir / "dem.toml", [&] {
    dem::DemParameters p;
    dem::load_case_parameters(p, (dir / "dem.toml").string());
  }, 7);
}

}  // namespace
}  // namespace demfem
