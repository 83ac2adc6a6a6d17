# Smoke tests of the experiment programs (examples/keypoint_experiments.cpp and
# examples/placing_table.cpp) at a tiny size: every stage of a sweep runs (data, training,
# result files, summarise with its table and plots) in seconds, with far too few steps
# for meaningful numbers. The full experiments are run by hand (docs/experiments.md).
# Only where the examples are configured (the Release build of scripts/test.sh). The exit
# status decides (no PASS_REGULAR_EXPRESSION, which would override it).
if(TARGET keypoint_experiments AND TARGET placing_table)
  set(_kg_smoke ${CMAKE_CURRENT_BINARY_DIR}/smoke_experiments)
  # The detector sweep: the reduced sweep's 11 jobs at 10 steps, then the table and the plots.
  add_test(NAME keypoint_experiments_smoke
    COMMAND sh -c "rm -rf '${_kg_smoke}/detector' && \
'$<TARGET_FILE:keypoint_experiments>' run --out '${_kg_smoke}/detector' --steps 10 --threads 1 && \
'$<TARGET_FILE:keypoint_experiments>' summarise --out '${_kg_smoke}/detector' \
--markdown '${_kg_smoke}/detector/table.md' --figures '${_kg_smoke}/detector/figures' && \
test -s '${_kg_smoke}/detector/table.md' && \
test $(ls '${_kg_smoke}/detector/results' | wc -l) -eq 11 && \
grep -q 'multimodal' '${_kg_smoke}/detector/table.md'")
  set_tests_properties(keypoint_experiments_smoke PROPERTIES FAIL_REGULAR_EXPRESSION "FAIL:")
  # --only: the full sweep cut to the mug's K = 2 multimodal jobs (5 seeds; 2 of them on
  # shard 1/2), summarised with the choice among seeds (one 2-subset of the 2 seeds run) and
  # the self-check table (--trainings 2: up to two trainings per job, every attempt recorded);
  # a filter that matches nothing is an error, not an empty success.
  add_test(NAME keypoint_experiments_only
    COMMAND sh -c "rm -rf '${_kg_smoke}/only' && \
'$<TARGET_FILE:keypoint_experiments>' run --out '${_kg_smoke}/only' --full --only proprio_helps_mug_K2_mm \
--shard 1/2 --steps 10 --threads 1 --trainings 2 && \
test $(ls '${_kg_smoke}/only/results' | wc -l) -eq 2 && \
grep -q 'max_attempts' '${_kg_smoke}/only/results/proprio_helps_mug_K2_mm_feature-add_p100_s2.json' && \
grep -q 'no_depth' '${_kg_smoke}/only/results/proprio_helps_mug_K2_mm_feature-add_p100_s2.json' && \
ls '${_kg_smoke}/only/results' | grep -q 'proprio_helps_mug_K2_mm_feature-add_p100_s2.json' && \
'$<TARGET_FILE:keypoint_experiments>' summarise --out '${_kg_smoke}/only' --markdown '${_kg_smoke}/only/t.md' \
--figures '${_kg_smoke}/only/fig' > /dev/null && grep -q '| mug | 2 | multimodal | 2 | 2 | 1 |' '${_kg_smoke}/only/t.md' && \
grep -q 'The self-check on the training frames' '${_kg_smoke}/only/t.md' && \
! '$<TARGET_FILE:keypoint_experiments>' run --out '${_kg_smoke}/only' --only _K7_ --steps 10 \
2> '${_kg_smoke}/only/err.txt' && grep -q 'matches no job' '${_kg_smoke}/only/err.txt'")
  # The placing table: the tasks, one job (20-step detectors on one thread, the multimodal one self-checked
  # with up to two trainings, 5-epoch networks, the schema's NMSE beside the networks'), the summary.
  add_test(NAME placing_table_smoke
    COMMAND sh -c "rm -rf '${_kg_smoke}/placing' && \
'$<TARGET_FILE:placing_table>' tasks --out '${_kg_smoke}/placing' && \
'$<TARGET_FILE:placing_table>' run --out '${_kg_smoke}/placing' --detector-steps 20 --detector-trainings 2 --detector-threads 1 --max-epochs 5 && \
'$<TARGET_FILE:placing_table>' summarise --out '${_kg_smoke}/placing' && \
test -s '${_kg_smoke}/placing/placing_tasks.png' && test -s '${_kg_smoke}/placing/jobs/t_g0_s0.json' && \
grep -q 'self_check' '${_kg_smoke}/placing/jobs/t_g0_s0.json' && \
grep -q '\"threads\": 1' '${_kg_smoke}/placing/jobs/t_g0_s0.json' && \
grep -q 'held_out_nmse_3d' '${_kg_smoke}/placing/jobs/t_g0_s0.json' && \
grep -q 'Ours (the schema), one-step NMSE' '${_kg_smoke}/placing/placing_table.md' && \
grep -q 'NMSE of the weights used for planning' '${_kg_smoke}/placing/placing_table.md' && \
grep -q 'Placing table (1 job' '${_kg_smoke}/placing/placing_table.md' && \
grep -q 'ours (schema)' '${_kg_smoke}/placing/placing_table.md'")
  set_tests_properties(placing_table_smoke PROPERTIES FAIL_REGULAR_EXPRESSION "FAIL:")
  # keypoint_experiments checks its arguments before any work: --help prints the usage (it used
  # to run a 4-minute training), a misspelt option or a malformed number exits 2 naming it.
  add_test(NAME keypoint_experiments_bad_options
    COMMAND sh -c "d=$(mktemp -d) && \
'$<TARGET_FILE:keypoint_experiments>' single --help > \"$d/h\"; rh=$?; \
'$<TARGET_FILE:keypoint_experiments>' single --rigidty 8 2> \"$d/e1\"; r1=$?; \
'$<TARGET_FILE:keypoint_experiments>' single --steps 6k 2> \"$d/e2\"; r2=$?; \
'$<TARGET_FILE:keypoint_experiments>' run --out \"$d/o\" --shard 1/2x 2> \"$d/e3\"; r3=$?; \
'$<TARGET_FILE:keypoint_experiments>' single --fusion concat 2> \"$d/e4\"; r4=$?; \
test $rh -eq 0 && grep -q 'usage:' \"$d/h\" && test $r1 -eq 2 && grep -q 'unknown option --rigidty' \"$d/e1\" && test $r2 -eq 2 && grep -q \"'6k' is not a whole number\" \"$d/e2\" && \
test $r3 -eq 2 && grep -q 'shard' \"$d/e3\" && test $r4 -eq 2 && grep -q 'fusion' \"$d/e4\" && test ! -e \"$d/o\" && rm -rf \"$d\"")
  # Its counts are whole numbers in range, or exit 2 naming the option before any work.
  add_test(NAME placing_table_bad_options
    COMMAND sh -c "d=$(mktemp -d) && \
'$<TARGET_FILE:placing_table>' run --out \"$d\" --detector-steps 6k 2> \"$d/e1\"; r1=$?; \
'$<TARGET_FILE:placing_table>' run --out \"$d\" --grasps 5 2> \"$d/e2\"; r2=$?; \
'$<TARGET_FILE:placing_table>' run --out \"$d\" --detector-trainings 0 2> \"$d/e3\"; r3=$?; \
'$<TARGET_FILE:placing_table>' run --out \"$d\" --detector-threads -1 2> \"$d/e4\"; r4=$?; \
test $r1 -eq 2 && grep -q 'detector-steps' \"$d/e1\" && test $r2 -eq 2 && grep -q 'grasps' \"$d/e2\" && \
test $r3 -eq 2 && grep -q 'detector-trainings' \"$d/e3\" && test $r4 -eq 2 && grep -q 'detector-threads' \"$d/e4\" && \
test ! -e \"$d/jobs\" && rm -rf \"$d\"")
endif()
# The main job's options are checked before any work: a feature map the 64x64 input cannot have,
# or a count or seed that is not a whole number, exits 2 naming the option (it used to read as 0, "the
# library's default", or fail after the data collection), and so does a detector option beside
# --ground-truth-keypoints, which trains no detector.
if(TARGET iiwa_pipeline)
  add_test(NAME iiwa_pipeline_bad_options
    COMMAND sh -c "d=$(mktemp -d) && \
'$<TARGET_FILE:iiwa_pipeline>' \"$d\" 1 --detector --detector-feature-map 24 2> \"$d/e1\"; r1=$?; \
'$<TARGET_FILE:iiwa_pipeline>' \"$d\" 1 --detector --detector-steps 6k 2> \"$d/e2\"; r2=$?; \
'$<TARGET_FILE:iiwa_pipeline>' \"$d\" 1x 2> \"$d/e3\"; r3=$?; \
'$<TARGET_FILE:iiwa_pipeline>' \"$d\" 1 --ground-truth-keypoints --detector-trainings 2 2> \"$d/e4\"; r4=$?; \
test $r1 -eq 2 && grep -q 'detector-feature-map' \"$d/e1\" && \
test $r2 -eq 2 && grep -q 'detector-steps' \"$d/e2\" && test $r3 -eq 2 && grep -q 'SEED' \"$d/e3\" && \
test $r4 -eq 2 && grep -q 'detector-trainings and --ground-truth-keypoints' \"$d/e4\" && \
test ! -e \"$d/dataset\" && rm -rf \"$d\"")
endif()
# The small example programs run, and check their own results: fit_and_place exits non-zero when
# the fit or the placing fails, placing_goals when the default planner reaches fewer than 98 % of
# its goals; contact_sheet writes its three sheets and a data set that reads back. Bad arguments
# exit 2 ("--help" was taken for contact_sheet's output folder, "3x" for fit_and_place's seed 3).
if(TARGET fit_and_place AND TARGET placing_goals AND TARGET contact_sheet)
  add_test(NAME small_examples_run
    COMMAND sh -c "d=$(mktemp -d) && \
'$<TARGET_FILE:fit_and_place>' 3 > \"$d/fp\" && grep -q '^OK' \"$d/fp\" && \
'$<TARGET_FILE:placing_goals>' --goals 5 > \"$d/pg\" && grep -q '^OK' \"$d/pg\" && \
'$<TARGET_FILE:contact_sheet>' \"$d/cs\" 16 mug > /dev/null && test -s \"$d/cs/contact_sheet.png\" && \
test -s \"$d/cs/contact_sheet_depth.png\" && test -s \"$d/cs/contact_sheet_starts.png\" && \
test -s \"$d/cs/dataset/index.json\" && \
'$<TARGET_FILE:fit_and_place>' 3x 2> \"$d/e1\"; r1=$?; \
'$<TARGET_FILE:contact_sheet>' --help > \"$d/h\"; rh=$?; \
'$<TARGET_FILE:contact_sheet>' \"$d/cs2\" 64x 2> \"$d/e2\"; r2=$?; \
'$<TARGET_FILE:contact_sheet>' \"$d/cs3\" 16 banana 2> \"$d/e3\"; r3=$?; \
test $r1 -eq 2 && grep -q 'SEED' \"$d/e1\" && test $rh -eq 0 && grep -q 'usage:' \"$d/h\" && test ! -e ./--help && \
test $r2 -eq 2 && grep -q 'IMAGE_SIZE' \"$d/e2\" && test $r3 -eq 1 && grep -q 'banana' \"$d/e3\" && \
test ! -e \"$d/cs2\" && rm -rf \"$d\"")
endif()
