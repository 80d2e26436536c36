// data::Transaction: what is written between its construction and Commit() is visible only after
// Commit(); a guard left without one (an exception in between) leaves the database as it was.

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <stdexcept>
#include <string>

#include "homeo/data/results_db.h"
#include "homeo/data/storage_error.h"

using namespace homeo::data;
namespace fs = std::filesystem;

namespace {
fs::path Tmp(const std::string& name) {
  const fs::path d = fs::temp_directory_path() / ("homeo_txn_" + name + std::to_string(getpid()));
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string One(ResultsDb& db, const std::string& sql) {
  const auto t = db.Query(sql);
  return t.rows.empty() || !t.rows[0][0] ? "" : *t.rows[0][0];
}

const std::string kEvents = "SELECT count(*) FROM events WHERE kind = 'test'";

ParetoRow Row(const std::string& point, const std::string& sense) {
  ParetoRow r;
  r.group = "{}";
  r.point = point;
  r.objective = "m";
  r.sense = sense;
  r.rank = 1;
  r.trials = r.n = 2;
  r.mean = 0.5;
  return r;
}
}  // namespace

TEST(Transaction, AnExceptionBeforeCommitLeavesTheDatabaseUnchanged) {
  const fs::path d = Tmp("abandon");
  const std::string path = (d / "r.sqlite").string();
  auto db = ResultsDb::OpenWriter(path);
  EXPECT_THROW(
      {
        Transaction tx(db);
        db.Event("test", "one");
        db.Event("test", "two");
        EXPECT_EQ(One(db, kEvents), "2");  // the writer sees its own rows
        throw std::runtime_error("between begin and commit");
      },
      std::runtime_error);
  EXPECT_EQ(One(db, kEvents), "0");
  auto reader = ResultsDb::OpenReader(path);
  EXPECT_EQ(One(reader, kEvents), "0");
  // The connection is out of the transaction: a new one begins and commits.
  {
    Transaction tx(db);
    db.Event("test", "three");
    tx.Commit();
  }
  EXPECT_EQ(One(reader, kEvents), "1");
}

TEST(Transaction, CommitMakesTheRowsVisibleToReaders) {
  const fs::path d = Tmp("commit");
  const std::string path = (d / "r.sqlite").string();
  auto db = ResultsDb::OpenWriter(path);
  auto reader = ResultsDb::OpenReader(path);
  {
    Transaction tx(db);
    db.Event("test", "one");
    EXPECT_EQ(One(reader, kEvents), "0");  // not yet committed
    tx.Commit();
    EXPECT_EQ(One(reader, kEvents), "1");
  }  // the destructor after a commit does nothing
  EXPECT_EQ(One(reader, kEvents), "1");
  // Rollback() with no transaction open does nothing; Begin/Commit by hand still work.
  db.Rollback();
  db.Begin();
  db.Event("test", "two");
  db.Rollback();
  EXPECT_EQ(One(reader, kEvents), "1");
  db.Begin();
  db.Event("test", "three");
  db.Commit();
  EXPECT_EQ(One(reader, kEvents), "2");
}

TEST(Transaction, AFailedParetoReplacementKeepsTheOldRows) {
  const fs::path d = Tmp("pareto");
  auto db = ResultsDb::OpenWriter((d / "r.sqlite").string());
  db.ReplacePareto("a", {Row("{\"x\": 1}", "max"), Row("{\"x\": 2}", "max")});
  const std::string count = "SELECT count(*) FROM pareto WHERE analysis = 'a'";
  EXPECT_EQ(One(db, count), "2");
  // The second row breaks the CHECK on sense after the old rows were deleted and one was written.
  EXPECT_THROW(db.ReplacePareto("a", {Row("{\"x\": 3}", "max"), Row("{\"x\": 4}", "sideways")}), StorageError);
  EXPECT_EQ(One(db, count), "2");
  EXPECT_EQ(One(db, "SELECT group_concat(point, ' ') FROM (SELECT point FROM pareto ORDER BY point)"),
            "{\"x\": 1} {\"x\": 2}");
  db.ReplacePareto("a", {Row("{\"x\": 5}", "min")});
  EXPECT_EQ(One(db, count), "1");
}

TEST(Transaction, ASchemaMismatchLeavesNoTransactionOpen) {
  const fs::path d = Tmp("schema");
  const std::string path = (d / "r.sqlite").string();
  {
    auto db = ResultsDb::OpenWriter(path);
    db.Query("UPDATE meta SET value = '99' WHERE name = 'schema_version'");
  }
  EXPECT_THROW(ResultsDb::OpenWriter(path), StorageError);
  // Nothing was left locked or half-written by the failed open.
  auto reader = ResultsDb::OpenReader(path);
  EXPECT_EQ(One(reader, "SELECT value FROM meta WHERE name = 'schema_version'"), "99");
  EXPECT_EQ(One(reader, "PRAGMA integrity_check"), "ok");
}
