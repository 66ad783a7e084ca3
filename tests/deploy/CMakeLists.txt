# Lint of the container, Compose and Kubernetes files. Nothing here needs a Docker engine
# or a cluster; `ctest -L deploy` runs them all. The tools come from scripts/install-deps.sh
# (yamllint, libxml2-utils, python3; python3-yaml comes with yamllint). What each check covers:
# tests/deploy/check_deploy.py --help, docs/deploy.md "What is tested".
set(_src ${PROJECT_SOURCE_DIR})
set(_check ${CMAKE_CURRENT_SOURCE_DIR}/check_deploy.py)

find_program(GONIOBIAS_YAMLLINT yamllint)
find_program(GONIOBIAS_XMLLINT xmllint)
# Debian's python3 first: it has PyYAML whenever yamllint is installed; another python3 earlier on
# PATH (pyenv, a venv) may not.
find_program(GONIOBIAS_DEPLOY_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH)
find_program(GONIOBIAS_DEPLOY_PYTHON python3)

# A test that fails with a message when a tool is missing (a silent skip would hide a broken setup).
function(goniobias_deploy_missing name tool package)
  add_test(NAME ${name}
           COMMAND sh -c "echo '${tool} not found: scripts/install-deps.sh installs ${package}'; exit 1")
  set_tests_properties(${name} PROPERTIES LABELS deploy)
endfunction()

if(GONIOBIAS_YAMLLINT)
  # Strict: warnings fail too. The repository's .yamllint is linted with the files.
  add_test(NAME deploy_yamllint
           COMMAND ${GONIOBIAS_YAMLLINT} -s -c ${_src}/.yamllint ${_src}/.yamllint ${_src}/deploy
           WORKING_DIRECTORY ${_src})
  set_tests_properties(deploy_yamllint PROPERTIES LABELS deploy TIMEOUT 120)
else()
  goniobias_deploy_missing(deploy_yamllint yamllint yamllint)
endif()

if(GONIOBIAS_XMLLINT)
  # A shell glob at test time, so a new profile file is linted without re-running CMake.
  add_test(NAME deploy_xmllint
           COMMAND sh -c "set -e; for f in deploy/qos/*.xml; do '${GONIOBIAS_XMLLINT}' --noout \"$f\"; echo \"ok: $f\"; done"
           WORKING_DIRECTORY ${_src})
  set_tests_properties(deploy_xmllint PROPERTIES LABELS deploy TIMEOUT 60)
else()
  goniobias_deploy_missing(deploy_xmllint xmllint libxml2-utils)
endif()

if(NOT GONIOBIAS_DEPLOY_PYTHON)
  goniobias_deploy_missing(deploy_python python3 python3)
  return()
endif()

add_test(NAME deploy_config_json
         COMMAND sh -c "rc=0; for f in deploy/config/*.json; do if '${GONIOBIAS_DEPLOY_PYTHON}' -m json.tool \"$f\" >/dev/null; then echo \"ok: $f\"; else echo \"FAIL: $f\"; rc=1; fi; done; exit $rc"
         WORKING_DIRECTORY ${_src})
set_tests_properties(deploy_config_json PROPERTIES LABELS deploy TIMEOUT 60)

# name -> check of check_deploy.py. Exit 77 = skipped (PyYAML missing, with the package to install).
foreach(_pair dockerfile:dockerfile configs:configs compose:compose k8s:k8s configmap_in_sync:configmap)
  string(REPLACE ":" ";" _p ${_pair})
  list(GET _p 0 _name)
  list(GET _p 1 _what)
  add_test(NAME deploy_${_name} COMMAND ${GONIOBIAS_DEPLOY_PYTHON} ${_check} --root ${_src} ${_what})
  set_tests_properties(deploy_${_name} PROPERTIES LABELS deploy TIMEOUT 60 SKIP_RETURN_CODE 77)
endforeach()

# kubectl kustomize deploy/k8s renders offline (kubectl is not a Debian package: skipped without it).
add_test(NAME deploy_kustomize
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/kustomize_render.sh ${_src} ${GONIOBIAS_DEPLOY_PYTHON})
set_tests_properties(deploy_kustomize PROPERTIES LABELS deploy TIMEOUT 60 SKIP_RETURN_CODE 77)

if(TARGET goniobias)
  # promtool check metrics on the /metrics text of a running serve (loopback UDP, a spare port and
  # domain). promtool comes with scripts/install-deps.sh --containers (Debian's prometheus);
  # skipped without it. Fails while a gauge's name ends in a suffix reserved for histograms and
  # summaries (_count, _sum, _bucket).
  add_test(NAME deploy_metrics_promtool
           COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/metrics_promtool.sh $<TARGET_FILE:goniobias>
                   ${_src}/deploy/qos/goniobias_qos.xml)
  set_tests_properties(deploy_metrics_promtool PROPERTIES LABELS "deploy;integration" TIMEOUT 60
                       SKIP_RETURN_CODE 77)

  # The service itself validates the cluster config: `serve --print-config` parses and validates
  # the file and the flags (all problems in one message) and exits without starting DDS.
  add_test(NAME deploy_k8s_config_accepted
           COMMAND $<TARGET_FILE:goniobias> serve --config ${_src}/deploy/config/goniobias-k8s.json
                   --qos-file ${_src}/deploy/qos/goniobias_qos.xml --print-config)
  set_tests_properties(deploy_k8s_config_accepted PROPERTIES LABELS deploy TIMEOUT 30)
  # Every `serve` command line of the Dockerfile, compose.yaml and the StatefulSet, as written there
  # (mounted paths mapped to the repository's files), is accepted by the built executable.
  add_test(NAME deploy_service_args
           COMMAND ${GONIOBIAS_DEPLOY_PYTHON} ${_check} --root ${_src} service-args
                   --exe $<TARGET_FILE:goniobias>)
  set_tests_properties(deploy_service_args PROPERTIES LABELS deploy TIMEOUT 120 SKIP_RETURN_CODE 77)
  # The runtime image installs `scripts/install-deps.sh --runtime`: those packages and their
  # dependencies must provide every library the executable links.
  add_test(NAME deploy_runtime_deps
           COMMAND ${GONIOBIAS_DEPLOY_PYTHON} ${_check} --root ${_src} runtime-deps
                   --exe $<TARGET_FILE:goniobias>)
  set_tests_properties(deploy_runtime_deps PROPERTIES LABELS deploy TIMEOUT 120 SKIP_RETURN_CODE 77)
endif()
