// Where the engine finds its aero tables (aero_selection.hpp, aero_data_dir): the
// explicit option, then $ASE_DATA_DIR, then the installed copy beside the running
// binary; never a path compiled into the library.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "ase/aero_selection.hpp"
#include "ase/errors.hpp"

namespace {

namespace fs = std::filesystem;

// Sets or unsets ASE_DATA_DIR for one test and restores it afterwards.
class ScopedDataDirEnv {
public:
    explicit ScopedDataDirEnv(const std::optional<std::string>& value) {
        if (const char* old = std::getenv("ASE_DATA_DIR")) old_ = old;
        if (value)
            setenv("ASE_DATA_DIR", value->c_str(), 1);
        else
            unsetenv("ASE_DATA_DIR");
    }
    ~ScopedDataDirEnv() {
        if (old_)
            setenv("ASE_DATA_DIR", old_->c_str(), 1);
        else
            unsetenv("ASE_DATA_DIR");
    }
    ScopedDataDirEnv(const ScopedDataDirEnv&) = delete;
    ScopedDataDirEnv& operator=(const ScopedDataDirEnv&) = delete;

private:
    std::optional<std::string> old_;
};

TEST(AeroDataDir, ExplicitOptionWinsOverEnvironment) {
    const ScopedDataDirEnv env(std::string("/nonexistent/env"));
    ase::AeroOptions o;
    o.data_dir = "/somewhere/aero";
    EXPECT_EQ(ase::aero_data_dir(o), "/somewhere/aero");
}

TEST(AeroDataDir, EnvironmentNamesTheFolderHoldingAero) {
    const ScopedDataDirEnv env(std::string("/opt/ase-data"));
    EXPECT_EQ(fs::path(ase::aero_data_dir({})), fs::path("/opt/ase-data") / "aero");
}

TEST(AeroDataDir, InstalledCandidatesAreBesideTheRunningBinary) {
    // This test binary is not installed: the candidates derive from its own folder,
    // <dir>/../share/ase/aero and <dir>/data/aero, not from any compiled-in path.
    const fs::path exe_dir = fs::read_symlink("/proc/self/exe").parent_path();
    const std::vector<std::string> places = ase::installed_aero_data_candidates();
    ASSERT_FALSE(places.empty());
    EXPECT_NE(std::find(places.begin(), places.end(),
                        (exe_dir.parent_path() / "share" / "ase" / "aero").string()),
              places.end());
    EXPECT_NE(std::find(places.begin(), places.end(), (exe_dir / "data" / "aero").string()),
              places.end());
    for (const std::string& p : places) EXPECT_TRUE(fs::path(p).is_absolute()) << p;
}

TEST(AeroDataDir, NotFoundNamesEveryPlaceTried) {
    const ScopedDataDirEnv env(std::nullopt);
    const std::vector<std::string> places = ase::installed_aero_data_candidates();
    for (const std::string& p : places)
        ASSERT_FALSE(fs::exists(fs::path(p) / "mazelsky_drischler.toml"))
            << "a copy is installed beside the test binary: " << p;
    try {
        ase::aero_data_dir({});
        FAIL() << "expected InvalidInput";
    } catch (const ase::InvalidInput& e) {
        const std::string msg = e.what();
        EXPECT_NE(msg.find("[aero] data_dir"), std::string::npos) << msg;
        EXPECT_NE(msg.find("ASE_DATA_DIR"), std::string::npos) << msg;
        for (const std::string& p : places) EXPECT_NE(msg.find(p), std::string::npos) << msg;
    }
}

}  // namespace
