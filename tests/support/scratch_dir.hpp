#pragma once
// A scratch folder of the running test alone. ctest runs every test of an executable as its own process,
// in parallel (scripts/test.sh -j), so two tests that wrote the same file name into one shared folder
// read each other's files (CI failed on exactly that); the test's name and the process id keep them apart.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>

namespace demfem::testing {

inline std::filesystem::path scratch_dir() {
  const ::testing::TestInfo* test = ::testing::UnitTest::GetInstance()->current_test_info();
  const std::string name = test ? std::string(test->test_suite_name()) + "." + test->name() : "no_test";
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / "demfem_test" / (name + "_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  return dir;
}

}  // namespace demfem::testing
