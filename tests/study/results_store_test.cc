#include "study/results_store.h"

#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "common/error.h"
#include "common/output.h"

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

// A record whose result carries `bytes` of payload, as a validation's flight series does.
EvaluationRecord MakeBigRecord(int task, int index, std::size_t bytes) {
  EvaluationRecord r = MakeRecord(task, index);
  r.result["series"] = std::string(bytes, static_cast<char>('a' + index % 26));
  return r;
}

// The i-th record of a long study's log: every other one 1 MiB, so that a few dozen lines make
// a log larger than the 16 MiB limit of whole-file inputs (a real study gets there with
// ~5,000 records of a few kB), and lines straddle the reader's buffer in many places.
EvaluationRecord LongStudyRecord(int i) {
  return i % 2 == 0 ? MakeBigRecord(0, i, (std::size_t{1} << 20) + 7 * i) : MakeRecord(0, i);
}

TEST_F(ResultsStoreTest, LogLargerThanTheInputFileLimitIsReadAndResumed) {
  constexpr int kRecords = 34;  // 17 of 1 MiB
  { ResultsStore store(dir_, OpenMode::kFresh, fingerprint_); }
  const fs::path log = fs::path(dir_) / ResultsStore::kLogName;
  {
    std::ofstream out(log, std::ios::app | std::ios::binary);
    for (int i = 0; i < kRecords; ++i) out << RecordToJson(LongStudyRecord(i)).dump() << "\n";
  }
  ASSERT_GT(fs::file_size(log), kMaxInputFileBytes);
  {
    ResultsStore store(dir_, OpenMode::kResume, fingerprint_);
    EXPECT_TRUE(store.resumed());
    EXPECT_FALSE(store.dropped_torn_line());
    ASSERT_EQ(store.loaded().size(), static_cast<std::size_t>(kRecords));
    EXPECT_EQ(store.loaded()[kRecords - 2], LongStudyRecord(kRecords - 2));
    EXPECT_EQ(store.loaded().back(), LongStudyRecord(kRecords - 1));
    EXPECT_THROW(store.Append(LongStudyRecord(3)), Error);  // the loaded keys are known
    store.Append(LongStudyRecord(kRecords));
  }
  // A kill in the middle of writing a big record, past the old 16 MiB limit.
  const std::uintmax_t whole_bytes = fs::file_size(log);
  {
    const std::string torn = RecordToJson(LongStudyRecord(kRecords + 2)).dump();
    std::ofstream(log, std::ios::app | std::ios::binary) << torn.substr(0, torn.size() / 2);
  }
  {
    ResultsStore store(dir_, OpenMode::kResume, fingerprint_);
    EXPECT_TRUE(store.dropped_torn_line());
    ASSERT_EQ(store.loaded().size(), static_cast<std::size_t>(kRecords + 1));
    EXPECT_EQ(store.loaded().back(), LongStudyRecord(kRecords));
    EXPECT_EQ(fs::file_size(log), whole_bytes);  // cut back to the last whole line
    store.Append(LongStudyRecord(kRecords + 2));
  }
  const std::vector<EvaluationRecord> all = ReadLog(dir_);  // what `primer report` reads
  ASSERT_EQ(all.size(), static_cast<std::size_t>(kRecords + 2));
  EXPECT_EQ(all[kRecords], LongStudyRecord(kRecords));
  EXPECT_EQ(all.back(), LongStudyRecord(kRecords + 2));
}

TEST_F(ResultsStoreTest, LineLongerThanTheLineLimitIsDamageNamingFileAndLine) {
  {
    ResultsStore store(dir_, OpenMode::kFresh, fingerprint_);
    store.Append(MakeRecord(0, 0));
  }
  const fs::path log = fs::path(dir_) / ResultsStore::kLogName;
  const std::string overlong(kMaxInputLineBytes + 1, 'x');
  // In the middle of the log, and as its last line with no newline: no record is that long,
  // so neither is a torn record to drop; nothing is cut.
  for (const bool last : {false, true}) {
    SCOPED_TRACE(last ? "last line" : "inside the log");
    fs::resize_file(log, RecordToJson(MakeRecord(0, 0)).dump().size() + 1);
    {
      std::ofstream out(log, std::ios::app | std::ios::binary);
      out << overlong;
      if (!last) out << "\n" << RecordToJson(MakeRecord(0, 1)).dump() << "\n";
    }
    const std::uintmax_t bytes = fs::file_size(log);
    for (const bool resume : {false, true}) {
      try {
        if (resume) {
          ResultsStore store(dir_, OpenMode::kResume, fingerprint_);
        } else {
          ReadLog(dir_);
        }
        FAIL() << "a line of " << overlong.size() << " bytes was read";
      } catch (const Error& e) {
        const std::string what = e.what();
        EXPECT_NE(what.find("evaluations.jsonl:2: line is longer than 16 MiB"), std::string::npos)
            << what;
      }
      EXPECT_EQ(fs::file_size(log), bytes);
    }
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
