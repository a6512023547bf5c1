# Tests of vehicle/autonomy (the onboard pipeline with the mission phases) on the lock-step
# simulator, and of the campaign runner (tools/campaign). They link the simulator; the
# autonomy library never does.
triton_add_gtest(test_input_buffer LABELS unit
  SOURCES test_input_buffer.cpp
  LIBS triton_autonomy)

if(TARGET triton_campaign)
  triton_add_gtest(test_autonomy LABELS integration TIMEOUT 600
    SOURCES test_autonomy.cpp
    LIBS triton_campaign)
  # The full intervention (~45 s) and the abort in each manipulation phase (four docked
  # rigs, ~2 min: label slow, outside the default suite).
  triton_add_gtest(test_intervention LABELS integration TIMEOUT 600
    SOURCES test_intervention.cpp
    LIBS triton_campaign)
  # Manipulation driven directly on the simulator (manip_rig.hpp): the link-loss failsafe in
  # each stage and resume (one docked intervention).
  triton_add_gtest(test_manipulation_failsafe LABELS integration TIMEOUT 600
    SOURCES test_manipulation_failsafe.cpp
    LIBS triton_campaign)
  # Manipulation's detection reports on the simulator's docked frames, against the truth.
  triton_add_gtest(test_manipulation_reports LABELS unit TIMEOUT 120
    SOURCES test_manipulation_reports.cpp
    LIBS triton_campaign)
  # A restart of the vehicle's process mid-mission: in a tool operation (abort), docked and on
  # the approach (resume). One docked intervention and two docking runs, ~1 min.
  triton_add_gtest(test_restart LABELS integration TIMEOUT 600
    SOURCES test_restart.cpp
    LIBS triton_campaign)
  # Water in a housing on the docking approach, the battery's reserve with the arm out (~30 s).
  triton_add_gtest(test_leak_battery LABELS integration TIMEOUT 600
    SOURCES test_leak_battery.cpp
    LIBS triton_campaign)
  triton_add_gtest(test_intervention_abort LABELS slow TIMEOUT 900
    SOURCES test_intervention_abort.cpp
    LIBS triton_campaign)
  # The exact world on the development seeds (regression of the figures the exact world
  # gave; docs/campaigns.md "Seeds").
  add_test(NAME campaign_paper_manipulation_nominal
    COMMAND triton-campaign --protocol paper-manipulation --scenarios tank --world nominal
            --trials 20 --seed 1 --jobs 2 --latency none
            --report ${CMAKE_BINARY_DIR}/campaign_paper_manipulation.json --min-successes 19)
  set_tests_properties(campaign_paper_manipulation_nominal PROPERTIES LABELS slow TIMEOUT 3600)
  triton_add_gtest(test_campaign LABELS integration TIMEOUT 300
    SOURCES test_campaign.cpp
    LIBS triton_campaign)
  # The latency modes: the option, the delayed exchange on the simulator (unit), and a short
  # trial in each mode (integration).
  triton_add_gtest(test_campaign_latency LABELS unit TIMEOUT 120
    SOURCES test_campaign_latency.cpp
    LIBS triton_campaign)
  triton_add_gtest(test_campaign_latency_trial LABELS integration TIMEOUT 300
    SOURCES test_campaign_latency_trial.cpp
    LIBS triton_campaign)
  # The paper's protocols, full length: outside the default suite. Lock-step (--latency none),
  # so their figures do not depend on the machine.
  add_test(NAME campaign_paper_tank_nominal
    COMMAND triton-campaign --protocol paper-tank --world nominal --seed 1 --jobs 2 --latency none
            --report ${CMAKE_BINARY_DIR}/campaign_paper_tank.json --min-successes 11)
  add_test(NAME campaign_paper_sea_nominal
    COMMAND triton-campaign --protocol paper-sea --world nominal --seed 1 --jobs 2 --latency none
            --report ${CMAKE_BINARY_DIR}/campaign_paper_sea.json --min-successes 5)
  set_tests_properties(campaign_paper_tank_nominal campaign_paper_sea_nominal
                       PROPERTIES LABELS slow TIMEOUT 3600)
  # paper-tank is 12 trials: a --trials is refused with the reason, before any trial runs.
  add_test(NAME campaign_paper_tank_refuses_trials
    COMMAND triton-campaign --protocol paper-tank --trials 3)
  set_tests_properties(campaign_paper_tank_refuses_trials PROPERTIES LABELS unit TIMEOUT 30
                       PASS_REGULAR_EXPRESSION "--trials 3: paper-tank is the paper's 12 trials")
endif()
