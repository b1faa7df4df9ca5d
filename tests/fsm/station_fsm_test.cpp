#include "fsm/station_fsm.hpp"

#include <gtest/gtest.h>

namespace platehand::fsm {
namespace {

using S = StationState;
using E = StationEvent;

// The specification, written out independently of the table.
S expected_successor(S s, Strategy st, StationAction a, bool cv_tf_docks) {
  switch (s) {
    case S::kNavigate:
      if (st == Strategy::kVl) return S::kDockVl;
      if (st == Strategy::kCvTf && cv_tf_docks) return S::kDockVl;
      return S::kLocalizeMarker;
    case S::kDockVl: return st == Strategy::kVl ? S::kSolvePose : S::kLocalizeMarker;
    case S::kLocalizeMarker:
    case S::kMarkerSearch: return st == Strategy::kCvTf ? S::kTouch : S::kSolvePose;
    case S::kTouch: return S::kSolvePose;
    case S::kSolvePose: return a == StationAction::kPlace ? S::kPlacePlate : S::kPickPlate;
    case S::kPlacePlate:
    case S::kPickPlate: return S::kRetract;
    case S::kRetract: return S::kDone;
    default: return s;
  }
}

S expected(S s, E e, Strategy st, StationAction a, bool cv_tf_docks) {
  if (s == S::kDone || s == S::kSafeStop) return s;
  if (e == E::kStepDone) return expected_successor(s, st, a, cv_tf_docks);
  if (e == E::kMarkerNotFound && s == S::kLocalizeMarker) return S::kMarkerSearch;
  if (e == E::kInstrumentMoved && (s == S::kLocalizeMarker || s == S::kMarkerSearch || s == S::kTouch)) return S::kLocalizeMarker;
  if (e == E::kTouchRetry && s == S::kTouch) return S::kTouch;
  if (e == E::kResidualHigh && (s == S::kTouch || s == S::kSolvePose)) return S::kLocalizeMarker;
  if (e == E::kPoseConfirmed && (s == S::kLocalizeMarker || s == S::kMarkerSearch)) return S::kSolvePose;
  return S::kSafeStop;
}

TEST(StationFsm, EveryStateEventPairForEveryStrategyAndAction) {
  int checked = 0;
  for (bool docks : {true, false})
    for (Strategy st : {Strategy::kVl, Strategy::kCv, Strategy::kCvTf})
      for (StationAction a : {StationAction::kPlace, StationAction::kPick})
        for (std::size_t si = 0; si < kStationStateCount; ++si)
          for (std::size_t ei = 0; ei < kStationEventCount; ++ei) {
            const auto s = static_cast<S>(si);
            const auto e = static_cast<E>(ei);
            EXPECT_EQ(station_transition(s, e, st, a, docks), expected(s, e, st, a, docks))
                << to_string(st) << (docks ? " docking " : " SLAM only ") << to_string(s) << " + " << to_string(e);
            ++checked;
          }
  EXPECT_EQ(checked, 2 * 3 * 2 * 11 * 9);
}

std::vector<S> happy_path(Strategy st, StationAction a) {
  auto [m, o] = station_start(st, a);
  std::vector<S> path{m.state};
  while (!o.finished) {
    std::tie(m, o) = station_step(m, E::kStepDone);
    path.push_back(m.state);
  }
  return path;
}

TEST(StationFsm, StrategiesRunTheStudysSteps) {
  EXPECT_EQ(happy_path(Strategy::kCvTf, StationAction::kPlace),
            (std::vector<S>{S::kNavigate, S::kDockVl, S::kLocalizeMarker, S::kTouch, S::kSolvePose, S::kPlacePlate,
                            S::kRetract, S::kDone}));
  EXPECT_EQ(happy_path(Strategy::kCv, StationAction::kPick),
            (std::vector<S>{S::kNavigate, S::kLocalizeMarker, S::kSolvePose, S::kPickPlate, S::kRetract, S::kDone}));
  EXPECT_EQ(happy_path(Strategy::kVl, StationAction::kPlace),
            (std::vector<S>{S::kNavigate, S::kDockVl, S::kSolvePose, S::kPlacePlate, S::kRetract, S::kDone}));
}

TEST(StationFsm, RecoveriesAreNamedAndBounded) {
  auto [m, o] = station_start(Strategy::kCvTf, StationAction::kPlace);
  m.state = S::kLocalizeMarker;
  auto [m1, o1] = station_step(m, E::kMarkerNotFound);
  EXPECT_EQ(m1.state, S::kMarkerSearch);
  EXPECT_EQ(o1.recovery, Recovery::kMarkerSearch);
  EXPECT_EQ(o1.job, StationJob::kMarkerSearch);
  auto [m2, o2] = station_step(m1, E::kSearchExhausted);
  EXPECT_EQ(m2.state, S::kSafeStop);
  EXPECT_EQ(o2.recovery, Recovery::kSafeState);
  EXPECT_EQ(m2.safe_stop_cause, E::kSearchExhausted);
  EXPECT_TRUE(o2.finished);

  StationMemory t = m;
  t.state = S::kTouch;
  for (int i = 0; i < t.limits.max_retouches; ++i) {
    auto [n, out] = station_step(t, E::kTouchRetry);
    EXPECT_EQ(n.state, S::kTouch);
    EXPECT_EQ(out.recovery, Recovery::kRetouchFace);
    t = n;
  }
  EXPECT_EQ(station_step(t, E::kTouchRetry).first.state, S::kSafeStop);  // past the limit

  StationMemory r = m;
  r.state = S::kTouch;
  auto [r1, ro1] = station_step(r, E::kResidualHigh);
  EXPECT_EQ(r1.state, S::kLocalizeMarker);
  EXPECT_EQ(ro1.recovery, Recovery::kLocalizeAgain);
  auto [r2, ro2] = station_step(r1, E::kInstrumentMoved);
  EXPECT_EQ(r2.state, S::kLocalizeMarker);
  EXPECT_EQ(ro2.recovery, Recovery::kFullRelocalization);
  EXPECT_EQ(station_step(r2, E::kInstrumentMoved).first.state, S::kSafeStop);  // max 2 relocalisations
}

TEST(StationFsm, TerminalStatesStay) {
  StationMemory m;
  m.state = S::kDone;
  for (std::size_t ei = 0; ei < kStationEventCount; ++ei) {
    auto [n, o] = station_step(m, static_cast<E>(ei));
    EXPECT_EQ(n.state, S::kDone);
    EXPECT_FALSE(o.finished);
    EXPECT_EQ(o.job, StationJob::kNone);
  }
}

TEST(StationFsm, ParsesStrategies) {
  Strategy s;
  EXPECT_TRUE(parse_strategy("CV+TF", s));
  EXPECT_EQ(s, Strategy::kCvTf);
  EXPECT_TRUE(parse_strategy("VL", s));
  EXPECT_FALSE(parse_strategy("touch", s));
}

}  // namespace
}  // namespace platehand::fsm
