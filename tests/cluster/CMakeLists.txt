# Tests against a real Slurm: each starts a private single-node cluster (slurm_local.sh run: its
# own munge key, slurm.conf, ports and state in a temp dir, stopped at the end even on failure).
# Where Slurm cannot start (not installed, not root) they say why and exit 77: skipped, not passed.
set(slurm_local ${CMAKE_CURRENT_SOURCE_DIR}/slurm_local.sh)

# slurm_local.sh's skip path itself: it must skip with a reason, never pass.
add_test(NAME cluster.Slurm.SkipsSayingWhy COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/skip_test.sh)
set_tests_properties(cluster.Slurm.SkipsSayingWhy PROPERTIES TIMEOUT 60)

# What EXECUTOR=slurm plans (make -n; runs without Slurm): the local stage commands, parts queued
# for their merge's array job, the Slurm variables as sbatch arguments per tool.
add_test(NAME cluster.Slurm.PlansTheLocalCommands COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/plan_test.sh ${CMAKE_SOURCE_DIR})
set_tests_properties(cluster.Slurm.PlansTheLocalCommands PROPERTIES TIMEOUT 60)

# pipelines/demo.mk (DRIVER=none, SHARDS=4) with EXECUTOR=slurm: byte-identical to a local run,
# parts as array jobs, a second make submits nothing, refused and failed jobs fail make by name.
add_test(NAME cluster.Slurm.DemoDagMatchesLocal
         COMMAND ${slurm_local} run ${CMAKE_CURRENT_SOURCE_DIR}/slurm_dag_test.sh ${CMAKE_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(cluster.Slurm.DemoDagMatchesLocal PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)

# Data-parallel Driver training: a 2-task `srun driver-sft train --preset tiny` inside the private
# cluster (ranks and master from Slurm's variables), its loss curve against a 1-process run; an
# sbatch script's own shell trains alone. slurm_local.sh's node has 2 CPUs: two 1-thread ranks.
add_test(NAME cluster.Srun.TrainMatchesOneProcess
         COMMAND ${slurm_local} run ${CMAKE_CURRENT_SOURCE_DIR}/srun_train_test.sh ${CMAKE_SOURCE_DIR}
                 ${CMAKE_BINARY_DIR}/bin)
set_tests_properties(cluster.Srun.TrainMatchesOneProcess PROPERTIES TIMEOUT 900 SKIP_RETURN_CODE 77)

navidrive_label_script_tests()
