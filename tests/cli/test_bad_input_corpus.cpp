// The bad-input corpus (issue 14): generated bad images and sphere files, each run through every subcommand
// that reads that kind of file. The contract for every pair: exit status 2, one line of output that names
// the problem (and the file, where the problem is the file's), and no output file created.
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "support/run_command.hpp"
#include "support/scratch_dir.hpp"

namespace fs = std::filesystem;

namespace {

struct Entry {
  std::string name;   // what is wrong
  std::string image;  // the image argument (path and any --dims)
  std::string says;   // words the one line must hold
};

fs::path corpus_dir() {
  return demfem::testing::scratch_dir();
}

std::string write_bytes(const std::string& name, const std::vector<std::uint8_t>& bytes) {
  const fs::path path = corpus_dir() / name;
  std::ofstream(path, std::ios::binary).write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
  return path.string();
}

/// An n^3 image, solid where `solid(i, j, k)` holds.
template <class Solid>
std::vector<std::uint8_t> cube(int n, Solid solid) {
  std::vector<std::uint8_t> v(std::size_t(n) * n * n);
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i) v[std::size_t((k * n + j) * n + i)] = solid(i, j, k) ? 1 : 0;
  return v;
}

std::vector<Entry> image_corpus() {
  const auto column = [](int i, int j, int) { return i >= 4 && i < 12 && j >= 4 && j < 12; };
  std::vector<std::uint8_t> good = cube(16, column);
  std::vector<Entry> corpus;
  const std::string raw = write_bytes("good.raw", good);
  corpus.push_back({"missing file", (corpus_dir() / "absent.raw").string() + " --dims 16 16 16", "absent.raw"});
  std::vector<std::uint8_t> cut(good.begin(), good.end() - 100);
  corpus.push_back({"truncated raw", write_bytes("truncated.raw", cut) + " --dims 16 16 16", "truncated.raw"});
  corpus.push_back({"wrong dimensions", raw + " --dims 16 16 17", "good.raw"});
  std::vector<std::uint8_t> grey = good;
  grey[5] = 200;
  corpus.push_back({"non-binary image", write_bytes("grey.raw", grey) + " --dims 16 16 16", "grey.raw"});
  corpus.push_back({"no solid", write_bytes("empty.raw", cube(16, [](int, int, int) { return false; })) + " --dims 16 16 16",
                    "empty.raw"});
  std::ofstream(corpus_dir() / "header.mhd") << "ObjectType = Image\nNDims = 3\nDimSize = 16 16 16\nElementType = MET_FLOAT\n"
                                                "ElementDataFile = good.raw\n";
  corpus.push_back({"unsupported MetaImage element type", (corpus_dir() / "header.mhd").string(), "header.mhd"});
  corpus.push_back({"NaN parameter", raw + " --dims 16 16 16 --voxel-size nan", "--voxel-size"});
  return corpus;
}

int lines(const std::string& text) {
  int n = 0;
  for (char c : text) n += c == '\n';
  return n;
}

/// Runs `demfem COMMAND IMAGE ... --out OUT` and checks the contract.
void expect_refused(const std::string& command, const std::string& extra, const std::string& out_name, const Entry& e) {
  const fs::path out = corpus_dir() / out_name;
  fs::remove_all(out);
  const auto r = demfem::testing::run_command(std::string(DEMFEM_BINARY) + " " + command + " " + e.image + extra + " --out " +
                                              out.string());
  EXPECT_EQ(r.status, 2) << command << ", " << e.name << ": " << r.output;
  EXPECT_EQ(lines(r.output), 1) << command << ", " << e.name << ": " << r.output;
  EXPECT_NE(r.output.find(e.says), std::string::npos) << command << ", " << e.name << ": " << r.output;
  EXPECT_FALSE(fs::exists(out)) << command << ", " << e.name << " left " << out;
}

}  // namespace

TEST(BadInputCorpus, EveryLoadingCommandRefusesASolidThatDoesNotJoinTheLoadedFaces) {
  // A horizontal slab: solid, but it does not join the loaded faces z = 0 and z = 16. Only the commands that
  // load the sample need that; a sphere model or a converted image of it is fine (spheres --clean is not).
  const Entry slab{"solid that does not connect the loaded faces",
                   write_bytes("slab.raw", cube(16, [](int, int, int k) { return k >= 6 && k < 10; })) + " --dims 16 16 16",
                   "slab.raw: solid cleaning: no face-connected solid component touches both loaded faces"};
  expect_refused("spheres", " --clean", "spheres.csv", slab);
  expect_refused("mesh", "", "mesh.msh", slab);
  expect_refused("fem", " --strains 0.01", "fem_out", slab);
}

TEST(BadInputCorpus, EveryImageCommandRefusesEveryBadImage) {
  for (const Entry& e : image_corpus()) {
    expect_refused("spheres", "", "spheres.csv", e);
    expect_refused("convert", "", "converted.mhd", e);
    expect_refused("mesh", "", "mesh.msh", e);
    expect_refused("fem", " --strains 0.01", "fem_out", e);
    expect_refused("sweep-spheres", "", "sweep_out", e);
  }
}
