#include <gtest/gtest.h>
#include <stdlib.h>

#include <stdexcept>
#include <string>

#include "runtime/data_listener.hpp"
#include "runtime/realtime_priority.hpp"

namespace dofc::runtime {
namespace {

// Sets an environment variable for one test and restores it.
class ScopedEnv {
 public:
  ScopedEnv(const char* name, const char* value) : name_(name) {
    if (const char* old = getenv(name)) {
      old_ = old;
      had_ = true;
    }
    if (value != nullptr) {
      setenv(name, value, 1);
    } else {
      unsetenv(name);
    }
  }
  ~ScopedEnv() {
    if (had_) {
      setenv(name_, old_.c_str(), 1);
    } else {
      unsetenv(name_);
    }
  }

 private:
  const char* name_;
  std::string old_;
  bool had_ = false;
};

TEST(Reaction, DefaultsToTheListenerAndRefusesUnknownValues) {
  {
    ScopedEnv e("DOFC_REACTION", nullptr);
    EXPECT_EQ(DataListener::FromEnvironment(), DataListener::Reaction::kListener);
  }
  {
    ScopedEnv e("DOFC_REACTION", "waitset");
    EXPECT_EQ(DataListener::FromEnvironment(), DataListener::Reaction::kWaitSet);
  }
  {
    ScopedEnv e("DOFC_REACTION", "listener");
    EXPECT_EQ(DataListener::FromEnvironment(), DataListener::Reaction::kListener);
  }
  ScopedEnv e("DOFC_REACTION", "spin");
  try {
    DataListener::FromEnvironment();
    FAIL();
  } catch (const std::invalid_argument& ex) {
    EXPECT_STREQ(ex.what(),
                 "DOFC_REACTION is 'spin', expected 'listener' or 'waitset' (or unset: listener)");
  }
}

TEST(RealtimePriority, OffUnlessAskedAndThenOnlyTheReceiveThreads) {
  {
    ScopedEnv e(RealtimePriority::kVariable, nullptr);
    const RealtimePriority r = RealtimePriority::FromEnvironment();
    EXPECT_EQ(r.priority, 0);
    EXPECT_EQ(r.CycloneThreadsXml(), "");
    std::string why;
    EXPECT_FALSE(r.ApplyToThisThread(&why));
    EXPECT_EQ(why, "off");
  }
  RealtimePriority r;
  r.priority = 20;
  r.permitted = true;
  const std::string xml = r.CycloneThreadsXml();
  EXPECT_NE(xml.find("<Thread Name=\"recv\">"), std::string::npos) << xml;
  EXPECT_NE(xml.find("<MultipleReceiveThreads>false</MultipleReceiveThreads>"), std::string::npos)
      << "Cyclone 0.10 schedules only the single receive thread by name";
  EXPECT_EQ(xml.find("tev"), std::string::npos) << "the event thread must stay SCHED_OTHER";
  EXPECT_NE(xml.find("<Priority>21</Priority>"), std::string::npos) << xml;
  r.permitted = false;
  EXPECT_EQ(r.CycloneThreadsXml(), "") << "not permitted: no real-time threads asked of Cyclone";
}

TEST(RealtimePriority, RefusesAPriorityOutOfRangeNamingTheVariable) {
  for (const char* bad : {"-1", "90", "high", "20x"}) {
    ScopedEnv e(RealtimePriority::kVariable, bad);
    try {
      RealtimePriority::FromEnvironment();
      FAIL() << bad;
    } catch (const std::invalid_argument& ex) {
      EXPECT_EQ(std::string(ex.what()),
                std::string("DOFC_RT_PRIORITY is '") + bad +
                    "', expected an integer in [0, 89] (0 or unset: no real-time priority)");
    }
  }
}

}  // namespace
}  // namespace dofc::runtime
