#include "study/results_store.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/error.h"

namespace primer::study {
namespace {
namespace fs = std::filesystem;

class ResultsStoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::string pattern = (fs::temp_directory_path() / "primer_store_XXXXXX").string();
    ASSERT_NE(::mkdtemp(pattern.data()), nullptr);
    scratch_ = pattern;
    dir_ = (scratch_ / "study").string();
  }
  void TearDown() override { fs::remove_all(scratch_); }
  std::string Read(const std::string& name) const {
    std::ifstream in(fs::path(dir_) / name);
    std::stringstream s;
    s << in.rdbuf();
    return s.str();
  }
  fs::path scratch_;
  std::string dir_;
  nlohmann::json fingerprint_ = {{"name", "t"}, {"seed", 7}};
};

EvaluationRecord MakeRecord(int task, int index) {
  EvaluationRecord r;
  r.task = task;
  r.index = index;
  r.seed = 42;
  r.status = index % 2 ? "ok" : "no_assembly";
  r.reason = index % 2 ? "" : "the linkage does not close at crank 90 deg";
  r.design = {{"x", 0.1 + 1.0 / 3.0 * index}, {"sites", {"L3b"}}};
  r.result = {{"objective", 1e-3 / 7.0 * (index + 1)}, {"feasible", true}};
  r.timing = {{"seconds", 0.5 * index}};
  return r;
}

TEST(EvaluationRecord, JsonRoundTripIsExactAndTimingIsNotCompared) {
  const EvaluationRecord r = MakeRecord(3, 5);
  const std::string line = RecordToJson(r).dump();
  const EvaluationRecord back = RecordFromJson(nlohmann::json::parse(line), "test");
  EXPECT_EQ(back, r);
  // Doubles survive the text exactly (the optimizer must see bit-identical values on resume).
  EXPECT_EQ(back.design["x"].get<double>(), r.design["x"].get<double>());
  EXPECT_EQ(back.timing, r.timing);
  EvaluationRecord other = r;
  other.timing = {{"seconds", 99}};
  EXPECT_EQ(other, r);
  other.result["objective"] = 1.0;
  EXPECT_FALSE(other == r);
}

TEST(EvaluationRecord, MalformedRecordsNameTheKey) {
  nlohmann::json j = RecordToJson(MakeRecord(0, 0));
  j.erase("status");
  EXPECT_THROW(
      {
        try {
          RecordFromJson(j, "f:3");
        } catch (const Error& e) {
          EXPECT_NE(std::string(e.what()).find("'status'"), std::string::npos) << e.what();
          throw;
        }
      },
      Error);
  j = RecordToJson(MakeRecord(0, 0));
  j["surprise"] = 1;
  EXPECT_THROW(RecordFromJson(j, "f:3"), Error);
}

TEST_F(ResultsStoreTest, AppendsOneLinePerRecordAndResumeLoadsThem) {
  {
    ResultsStore store(dir_, OpenMode::kFresh, fingerprint_);
    EXPECT_FALSE(store.resumed());
    store.Append(MakeRecord(0, 0));
    store.Append(MakeRecord(0, 1));
    EXPECT_THROW(store.Append(MakeRecord(0, 1)), Error);  // a key is stored once
  }
  const std::string text = Read(ResultsStore::kLogName);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2);
  ResultsStore store(dir_, OpenMode::kResume, fingerprint_);
  EXPECT_TRUE(store.resumed());
  ASSERT_EQ(store.loaded().size(), 2u);
  EXPECT_EQ(store.loaded()[1], MakeRecord(0, 1));
  EXPECT_FALSE(store.dropped_torn_line());
}

TEST_F(ResultsStoreTest, TornLastLineIsDroppedAndTheNextAppendStartsClean) {
  {
    ResultsStore store(dir_, OpenMode::kFresh, fingerprint_);
    store.Append(MakeRecord(0, 0));
  }
  const std::string whole = RecordToJson(MakeRecord(0, 1)).dump();
  {
    std::ofstream log(fs::path(dir_) / ResultsStore::kLogName, std::ios::app);
    log << whole.substr(0, whole.size() / 2);  // a kill in the middle of the write
  }
  {
    ResultsStore store(dir_, OpenMode::kResume, fingerprint_);
    EXPECT_TRUE(store.dropped_torn_line());
    ASSERT_EQ(store.loaded().size(), 1u);
    store.Append(MakeRecord(0, 1));
  }
  const std::vector<EvaluationRecord> all = ReadLog(dir_);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[1], MakeRecord(0, 1));
}

TEST_F(ResultsStoreTest, DamageInsideTheLogIsRefused) {
  {
    ResultsStore store(dir_, OpenMode::kFresh, fingerprint_);
    store.Append(MakeRecord(0, 0));
  }
  {
    std::ofstream log(fs::path(dir_) / ResultsStore::kLogName, std::ios::app);
    log << "{not json\n" << RecordToJson(MakeRecord(0, 1)).dump() << "\n";
  }
  try {
    ResultsStore store(dir_, OpenMode::kResume, fingerprint_);
    FAIL() << "a damaged store was opened";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("evaluations.jsonl:2"), std::string::npos) << e.what();
  }
}

TEST_F(ResultsStoreTest, FreshRunRefusesAnUnfinishedStudyAndReplacesAFinishedOne) {
  {
    ResultsStore store(dir_, OpenMode::kFresh, fingerprint_);
    store.Append(MakeRecord(0, 0));
  }
  try {
    ResultsStore store(dir_, OpenMode::kFresh, fingerprint_);
    FAIL() << "an unfinished study was overwritten";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("--resume"), std::string::npos) << e.what();
  }
  {
    ResultsStore store(dir_, OpenMode::kResume, fingerprint_);
    store.WriteOutput("summary.json", "{}\n");
    store.MarkComplete();
  }
  EXPECT_TRUE(ReadMarker(dir_)["complete"].get<bool>());
  {
    ResultsStore store(dir_, OpenMode::kFresh, fingerprint_);
    EXPECT_TRUE(store.loaded().empty());
  }
  EXPECT_EQ(Read(ResultsStore::kLogName), "");
  EXPECT_FALSE(fs::exists(fs::path(dir_) / "summary.json"));
}

TEST_F(ResultsStoreTest, ResumeRefusesAnotherStudyAndForeignFilesAreRefused) {
  { ResultsStore store(dir_, OpenMode::kFresh, fingerprint_); }
  nlohmann::json other = fingerprint_;
  other["seed"] = 8;
  EXPECT_THROW(ResultsStore(dir_, OpenMode::kResume, other), Error);
  const std::string home = (scratch_ / "home").string();
  fs::create_directories(home);
  std::ofstream(fs::path(home) / "thesis.tex") << "precious";
  try {
    ResultsStore store(home, OpenMode::kFresh, fingerprint_);
    FAIL() << "a directory of other files was used";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("thesis.tex"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::exists(fs::path(home) / "thesis.tex"));
}

TEST_F(ResultsStoreTest, SecondStoreOnTheSameDirectoryIsLockedOut) {
  ResultsStore store(dir_, OpenMode::kFresh, fingerprint_);
  try {
    ResultsStore second(dir_, OpenMode::kResume, fingerprint_);
    FAIL() << "two runs into one directory";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("another primer run"), std::string::npos) << e.what();
  }
  // The output layer's RunDirectory takes the same lock.
  EXPECT_THROW(RunDirectory(dir_, "simulate", {"summary.json"}), Error);
}

}  // namespace
}  // namespace primer::study
