# System tests (label "system"): the real axybd and the real axyb-sim-cell as separate processes
# over real LCM (udpm on loopback, ttl=0, one port per test), and the generated Java and Python
# bindings decoding what axybd really published.

# The simulated cell on its own (no daemon): plan, motion, noise, dropouts, truth files.
axyb_add_test(NAME simcell SOURCES test_simcell.c LIBS axyb_simcell axyb_formats LABELS sim
              TIMEOUT 60)
# The cell's shared command-line options (simcell_option, the parsers, the help fragment).
axyb_add_test(NAME simcell_options SOURCES test_simcell_options.c LIBS axyb_simcell LABELS sim
              TIMEOUT 30)

if(NOT TARGET axybd)
  message(STATUS "tests/system: no axybd target yet, system tests skipped")
  return()
endif()

set(scenarios clean dropouts moving truth record)
set(i 0)
foreach(s IN LISTS scenarios)
  axyb_add_test(NAME system_${s} SOURCES test_converge.c syshelp.c
                LIBS axyb_simcell axyb_formats axyb_lcmtypes LABELS system TIMEOUT 90)
  target_compile_definitions(system_${s} PRIVATE SYS_SCENARIO=${i})
  add_dependencies(system_${s} axybd axyb-sim-cell)
  math(EXPR i "${i} + 1")
endforeach()

# Issue 10's trust scenarios (test_trust.c): the stream hijack on each input, signed inputs.
set(i 0)
foreach(s hijack_tracker hijack_joints signed hijack_frame)
  axyb_add_test(NAME system_${s} SOURCES test_trust.c syshelp.c
                LIBS axyb_simcell axyb_formats axyb_lcmtypes axyb_auth axybd_core LABELS system
                TIMEOUT 90)
  target_compile_definitions(system_${s} PRIVATE TRUST_SCENARIO=${i})
  add_dependencies(system_${s} axybd axyb-sim-cell)
  math(EXPR i "${i} + 1")
endforeach()

# Issue 14: axybd's kinematic calibration against a simulated robot off its nominal model
# (axyb-sim-cell --model), and the BASE/TOOL-only path with [solve] kinematics = false.
set(i 0)
foreach(s kinematics kinematics_off kinematics_urdf)
  axyb_add_test(NAME system_${s} SOURCES test_kinematics_daemon.c syshelp.c
                LIBS axyb_simcell axyb_formats axyb_lcmtypes axybd_core LABELS system TIMEOUT 90)
  target_compile_definitions(system_${s} PRIVATE KIN_SCENARIO=${i})
  add_dependencies(system_${s} axybd axyb-sim-cell)
  math(EXPR i "${i} + 1")
endforeach()

# The children of a killed test die with it (tests/test_spawn.h, sys_spawn), test_spawn_death.c.
axyb_add_test(NAME system_spawn_death SOURCES test_spawn_death.c syshelp.c
              LIBS axyb_formats axyb_lcmtypes LABELS system TIMEOUT 60)
add_dependencies(system_spawn_death axyb-sim-cell)

# A failed kinematic solve's last_error clears once a later one succeeds (a 16-joint arm: too
# few pairs for its 76 parameters at first), test_kin_error.c.
axyb_add_test(NAME system_kinematics_error SOURCES test_kin_error.c syshelp.c
              LIBS axyb_formats axyb_lcmtypes LABELS system TIMEOUT 150)
add_dependencies(system_kinematics_error axybd axyb-sim-cell)

# Issue 13's [station] mode: continuous (a 23 ms late tracker recovered with BASE and TOOL) and
# stations said explicitly (unchanged by the late tracker), both (station pairs beside the
# continuous solve, which is published), a hostile second tracker publisher during continuous
# motion (continuous_hijack), a SOLVE command in continuous mode (continuous_command),
# test_continuous.c.
set(i 0)
foreach(s continuous stations_mode both_modes continuous_hijack continuous_command)
  axyb_add_test(NAME system_${s} SOURCES test_continuous.c syshelp.c
                LIBS axyb_simcell axyb_formats axyb_lcmtypes LABELS system TIMEOUT 90)
  target_compile_definitions(system_${s} PRIVATE CONT_SCENARIO=${i})
  add_dependencies(system_${s} axybd axyb-sim-cell axyb-command)
  math(EXPR i "${i} + 1")
endforeach()

# Issue 12's drift watch (test_drift.c): a tracker bump names BASE, a tool bump TOOL; the
# re-calibration converges to the moved truth; a restart between the drift and the
# re-calibration comes back in the drift (drift.json).
set(i 0)
foreach(s base tool restart)
  axyb_add_test(NAME system_drift_${s} SOURCES test_drift.c syshelp.c
                LIBS axyb_simcell axyb_formats axyb_lcmtypes axybd_core LABELS system TIMEOUT 90)
  target_compile_definitions(system_drift_${s} PRIVATE DRIFT_SCENARIO=${i})
  add_dependencies(system_drift_${s} axybd axyb-sim-cell)
  math(EXPR i "${i} + 1")
endforeach()

# system_record also records the session with lcm-logger; the decode tests read that log.
set(session ${CMAKE_CURRENT_BINARY_DIR}/daemon-session.lcm)
set_tests_properties(system_record PROPERTIES FIXTURES_SETUP daemon_session)

if(Python3_Interpreter_FOUND)
  add_test(NAME lcm_decode_python
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/lcm_decode.py ${session})
  set_tests_properties(lcm_decode_python PROPERTIES
    LABELS system FIXTURES_REQUIRED daemon_session TIMEOUT 60
    ENVIRONMENT "PYTHONPATH=${AXYB_LCM_PYTHONPATH}")
endif()

if(DEFINED AXYB_LCM_JAR)
  # Compiled against the generated jar; run with the CLASSPATH axyb-spy hands lcm-spy.
  set(classes ${CMAKE_CURRENT_BINARY_DIR}/java)
  add_custom_command(
    OUTPUT ${classes}/AxybDecode.class
    COMMAND ${CMAKE_COMMAND} -E make_directory ${classes}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -cp /usr/share/java/lcm.jar:${AXYB_LCM_JAR}
            -d ${classes} ${CMAKE_CURRENT_SOURCE_DIR}/AxybDecode.java
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/AxybDecode.java axyb_lcmtypes_java ${AXYB_LCM_JAR}
    COMMENT "javac AxybDecode")
  add_custom_target(axyb_decode_java ALL DEPENDS ${classes}/AxybDecode.class)
  add_test(NAME lcm_decode_java
           COMMAND sh -c "cp=$(\"$0\" --jar \"$1\" --print-classpath) && exec java -cp \"$cp:$2\" AxybDecode \"$3\""
                   ${PROJECT_SOURCE_DIR}/tools/axyb-spy ${AXYB_LCM_JAR} ${classes} ${session})
  set_tests_properties(lcm_decode_java PROPERTIES
    LABELS system FIXTURES_REQUIRED daemon_session TIMEOUT 60)
endif()

# Replay tests (label "replay"): recorded sessions from tests/data/ replayed into axybd through
# LCM's file://LOG?speed=0 provider by tools/axyb-replay, compared with their goldens (the
# daemon's earlier output) and with the simulator's truth each session was recorded from
# (tests/data/record-sessions writes both).
set(data ${PROJECT_SOURCE_DIR}/tests/data)
foreach(s clean dropouts moving)
  if(EXISTS ${data}/${s}.lcm AND EXISTS ${data}/${s}.golden.json)
    add_test(NAME replay_${s}
             COMMAND ${PROJECT_SOURCE_DIR}/tools/axyb-replay ${data}/${s}.lcm
                     --golden ${data}/${s}.golden.json --truth ${data}/${s}.truth.json
                     --config ${data}/replay.conf --daemon $<TARGET_FILE:axybd> --timeout 20)
    set_tests_properties(replay_${s} PROPERTIES LABELS "replay" TIMEOUT 40)
  endif()
endforeach()

# Fault injection: SIGKILL at 20 random moments during collection, restarted each time on the
# same state directory with the simulated cell running; every state file must parse every time.
axyb_add_test(NAME system_faults SOURCES test_faults.c syshelp.c
              LIBS axyb_simcell axyb_formats axyb_lcmtypes axybd_core LABELS system TIMEOUT 90)
add_dependencies(system_faults axybd axyb-sim-cell)
# The truth check can fail: clean.lcm (eq. (41)) against the dropouts session's truth (TOOL
# turned 40 deg, BASE moved) must be refused.
if(EXISTS ${data}/clean.lcm AND EXISTS ${data}/dropouts.truth.json)
  add_test(NAME replay_wrong_truth
           COMMAND ${PROJECT_SOURCE_DIR}/tools/axyb-replay ${data}/clean.lcm
                   --golden ${data}/clean.golden.json --truth ${data}/dropouts.truth.json
                   --config ${data}/replay.conf --daemon $<TARGET_FILE:axybd> --timeout 20)
  set_tests_properties(replay_wrong_truth PROPERTIES LABELS "replay" TIMEOUT 40
                       PASS_REGULAR_EXPRESSION "tool_in_flange  vs truth: [^\n]* WRONG")
endif()

# Issue 12's live guidance: AXYB_GUIDANCE decoded after each pair, the predicted std falling,
# suggestions within the model's limits, and the target gating "calibrated".
axyb_add_test(NAME system_guidance SOURCES test_guidance.c syshelp.c
              LIBS axyb_simcell axyb_formats axyb_lcmtypes LABELS system TIMEOUT 90)
add_dependencies(system_guidance axybd axyb-sim-cell)
