# The motion-index pipeline as file targets (docs/formats.md has their files):
#
#   mocap files ─ mocap-parse ─▶ motions.jsonl ─ keyframe ─▶ keyframes.jsonl (ACE)
#                                                          ▶ keyframes-ce.jsonl (CE, for the §6.1 counts)
#   keyframes ─ elastic ─▶ dist-L1.csv … dist-L5.csv, dist-body.csv          (elastic match, Eq. 6–8)
#                        ▶ dist-body-nc.csv, dist-body-nn.csv, dist-body-dtw.csv (Fig. 7 baselines)
#   dist-body.csv ─ nncluster ─▶ clusters.json   (the §4.1 clustering on its own, to inspect)
#   dist-*.csv ─ indextree ─▶ index.json ─ retrieve eval ─▶ metrics.json, pr.csv, pr.svg
#                                        ─ retrieve render ─▶ result.svg, strip.svg
#
# Usage (from anywhere; scripts/eval.sh and scripts/demo.sh call it):
#   make -f scripts/Makefile -j2 DATA_DIR=../shared/data/bandai-namco-1 \
#        LABELS=../shared/data/bandai-namco-1/labels.csv OUT=out/bandai
#   make -f scripts/Makefile -q ...   # exit 0: everything is up to date
#
# Every target is a real file whose prerequisites include the binary that
# makes it and a stamp of the options it is made with (below), so a re-run
# with nothing changed does nothing, a rebuilt binary redoes exactly the
# stages it feeds, and a changed option (`make TOP=3`, `ELASTIC_OPTS=…`)
# redoes exactly the stages that take it. Outputs are written atomically
# by the binaries; .DELETE_ON_ERROR removes anything a failed recipe left.
# `make -j` runs the nine distance matrices in parallel.
#
# A folder that mixes skeletons: mocap-parse skips and reports the files
# whose skeleton does not map and fails (exit 1), so make stops; give the
# skeletons a mapping file (PARSE_OPTS=--mapping skeletons.json) or let it
# skip them (PARSE_OPTS=--on-error skip).

SHELL := bash
.SHELLFLAGS := -euo pipefail -c
.DELETE_ON_ERROR:
.SUFFIXES:
MAKEFLAGS += --warn-undefined-variables --no-builtin-rules

ROOT := $(abspath $(dir $(lastword $(MAKEFILE_LIST)))..)

# Folder of mocap files (searched recursively: *.bvh, *.amc; ASF skeletons
# are found by mocap-parse's conventions).
DATA_DIR ?= $(ROOT)/out/demo/library
# Labels CSV (header with `file` and `label`); empty for none.
LABELS ?= $(wildcard $(DATA_DIR)/labels.csv)
# Output folder.
OUT ?= $(ROOT)/out/pipeline
# Where the stage binaries are.
BIN ?= $(ROOT)/target/release
# Query clip for the pictures (default: the first motion file by name).
QUERY ?= $(firstword $(MOTION_FILES))
# Results shown in result.svg.
TOP ?= 5
# Distance metrics compared with elastic match on the full body (Fig. 7),
# each from its matrix as it is (the elastic body matrix too, so the
# comparison is on equal terms: brute force and the tree add the index's
# density scaling, docs/retrieval.md).
BASELINES ?= nc nn dtw
# Matrix files: csv (the text contract) or npy (binary f32 with an
# .ids.json sidecar, docs/formats.md; for large libraries).
MATRIX_EXT ?= csv
# The configuration (docs/retrieval.md measures each choice):
#   PAPER=1      the paper's: §3 rotation features, ACE key-frames, Eq. 7
#                default level weights, the flat index tree of §4
#                (indextree --paper) (the other variables are ignored);
#   FEATURES     mocap-parse families (empty: its default, position,
#                trajectory, shape and support), e.g. FEATURES=position,velocity;
#   FRAMES       uniform (RATE frames a second), ace or ce;
#   WEIGHTS      level weights of the full-body match;
#   PARAMS       a params file from `tune` (key-framing and matching then
#                come from it; FRAMES, RATE and WEIGHTS are ignored).
PAPER ?= 0
FEATURES ?=
FRAMES ?= uniform
RATE ?= 10
WEIGHTS ?= 1,1,1,1,1
PARAMS ?=
# The peer a user would write by hand (issue: DTW over root-relative world
# joint positions at 10 fps); PEER= (empty) leaves it out.
PEER ?= posdtw
# Extra options per stage (e.g. PARSE_OPTS=--mapping map.json).
PARSE_OPTS ?=
KEYFRAME_OPTS ?=
ELASTIC_OPTS ?=
INDEX_OPTS ?=
CLUSTER_OPTS ?=
EVAL_OPTS ?=
RENDER_OPTS ?=

DEFAULT_INDEX :=
PARAMS_OPT :=
ifeq ($(PAPER),1)
DEFAULT_PARSE := --paper
DEFAULT_INDEX := --paper
DEFAULT_KEYFRAME := --paper
# Eq. 7's weights with the measured normalisation of Eq. 6 (docs/elastic.md;
# `elastic --paper` would also sum as written).
DEFAULT_ELASTIC := --weights 1,0.8,0.6,0.4,0.2
else ifneq ($(PARAMS),)
DEFAULT_PARSE := $(if $(FEATURES),--features $(FEATURES))
DEFAULT_KEYFRAME := --params '$(PARAMS)'
DEFAULT_ELASTIC := --params '$(PARAMS)'
# indextree and retrieve check the matrices and the index against it.
PARAMS_OPT := --params '$(PARAMS)'
else
DEFAULT_PARSE := $(if $(FEATURES),--features $(FEATURES))
DEFAULT_KEYFRAME := --method $(FRAMES) $(if $(filter uniform,$(FRAMES)),--rate $(RATE))
DEFAULT_ELASTIC := --weights $(WEIGHTS)
endif

LEVELS := L1 L2 L3 L4 L5 body
MOTION_FILES := $(sort $(shell find '$(DATA_DIR)' -type f \( -iname '*.bvh' -o -iname '*.amc' \) 2>/dev/null))
SKELETON_FILES := $(sort $(shell find '$(DATA_DIR)' -type f -iname '*.asf' 2>/dev/null))
MATRICES := $(LEVELS:%=$(OUT)/dist-%.$(MATRIX_EXT))
BASELINE_MATRICES := $(BASELINES:%=$(OUT)/dist-body-%.$(MATRIX_EXT))
PEER_MATRIX := $(PEER:%=$(OUT)/dist-body-%.$(MATRIX_EXT))
LABELS_OPT := $(if $(LABELS),--labels '$(LABELS)',)
TIMES := $(OUT)/times

# Option stamps: $(call stamp,NAME,VARIABLES) is the file $(STAMPS)/NAME
# holding VARIABLES' values as `VAR=value` words. It is rewritten, and so
# gets a new time, only when they differ from what it holds, and it is
# written while make reads this file ($(file …)), not by a recipe, so
# `make -q` and "Nothing to be done" stay true when nothing changed.
# The values are read by name, so they may hold commas.
STAMPS := $(OUT)/.options
stamp_text = $(foreach v,$(2),$(v)=$($(v)))
same_text = $(and $(findstring x$(1),x$(2)),$(findstring x$(2),x$(1)))
stamp = $(STAMPS)/$(1)$(if $(and $(wildcard $(STAMPS)/$(1)),$(call same_text,$(file <$(STAMPS)/$(1)),$(call stamp_text,$(1),$(2)))),,$(shell mkdir -p '$(STAMPS)')$(file >$(STAMPS)/$(1),$(call stamp_text,$(1),$(2))))

# Runs a recipe and records "start end" wall-clock seconds in
# $(TIMES)/<name>, which build_s.txt adds up.
# $(call timed,name,command)
define timed
s=$$(date +%s.%N); $(2); e=$$(date +%s.%N); mkdir -p '$(TIMES)'; echo "$$s $$e" > '$(TIMES)/$(1)'
endef

.PHONY: all index matrices pictures clean
all: $(OUT)/metrics.json $(OUT)/result.svg $(OUT)/strip.svg $(OUT)/clusters.json
index: $(OUT)/index.json
matrices: $(MATRICES) $(BASELINE_MATRICES)
pictures: $(OUT)/result.svg $(OUT)/strip.svg

ifeq ($(strip $(MOTION_FILES)),)
$(error no *.bvh or *.amc files under DATA_DIR='$(DATA_DIR)')
endif

# A missing binary is a set-up error, not something to build here: the
# scripts build them once (cargo build --release --bins) before make.
$(BIN)/%:
	@echo "missing binary $@: run 'cargo build --release --bins' (or set BIN=...)" >&2; exit 2

$(OUT):
	mkdir -p '$@'

$(OUT)/motions.jsonl: $(MOTION_FILES) $(SKELETON_FILES) $(LABELS) $(BIN)/mocap-parse \
  $(call stamp,parse,DATA_DIR MOTION_FILES SKELETON_FILES LABELS DEFAULT_PARSE PARSE_OPTS) | $(OUT)
	$(call timed,parse,'$(BIN)/mocap-parse' $(LABELS_OPT) $(DEFAULT_PARSE) $(PARSE_OPTS) -o '$@' '$(DATA_DIR)')

$(OUT)/keyframes.jsonl: $(OUT)/motions.jsonl $(PARAMS) $(BIN)/keyframe \
  $(call stamp,keyframe,PARAMS DEFAULT_KEYFRAME KEYFRAME_OPTS)
	$(call timed,keyframe,'$(BIN)/keyframe' $(DEFAULT_KEYFRAME) $(KEYFRAME_OPTS) -o '$@' '$<')

# The §6.1 comparison always uses the paper's extractors on the paper's
# features, whatever the matching uses.
$(OUT)/paper/motions.jsonl: $(MOTION_FILES) $(SKELETON_FILES) $(LABELS) $(BIN)/mocap-parse \
  $(call stamp,parse-others,DATA_DIR MOTION_FILES SKELETON_FILES LABELS PARSE_OPTS) | $(OUT)
	mkdir -p '$(OUT)/paper'
	'$(BIN)/mocap-parse' $(LABELS_OPT) --paper $(PARSE_OPTS) -o '$@' '$(DATA_DIR)'

$(OUT)/keyframes-ace.jsonl: $(OUT)/paper/motions.jsonl $(BIN)/keyframe
	'$(BIN)/keyframe' --paper --method ace -o '$@' '$<'

$(OUT)/keyframes-ce.jsonl: $(OUT)/paper/motions.jsonl $(BIN)/keyframe
	'$(BIN)/keyframe' --paper --method ce -o '$@' '$<'

# The peer: plain DTW (dtaidistance's dtw_ndim) over every canonical joint
# relative to the file's root joint, world axes and units, 10 frames a second.
$(OUT)/peer/motions.jsonl: $(MOTION_FILES) $(SKELETON_FILES) $(LABELS) $(BIN)/mocap-parse \
  $(call stamp,parse-others,DATA_DIR MOTION_FILES SKELETON_FILES LABELS PARSE_OPTS) | $(OUT)
	mkdir -p '$(OUT)/peer'
	'$(BIN)/mocap-parse' $(LABELS_OPT) --features world $(PARSE_OPTS) -o '$@' '$(DATA_DIR)'

$(OUT)/peer/keyframes.jsonl: $(OUT)/peer/motions.jsonl $(BIN)/keyframe
	'$(BIN)/keyframe' --method uniform --rate 10 -o '$@' '$<'

$(OUT)/dist-body-posdtw.$(MATRIX_EXT): $(OUT)/peer/motions.jsonl $(OUT)/peer/keyframes.jsonl $(BIN)/elastic
	'$(BIN)/elastic' matrix --level body --metric dtw --weights 1,1,1,1,1 \
	  --motions '$(OUT)/peer/motions.jsonl' --keyframes '$(OUT)/peer/keyframes.jsonl' -o '$@'

$(OUT)/dist-%.$(MATRIX_EXT): $(OUT)/motions.jsonl $(OUT)/keyframes.jsonl $(PARAMS) $(BIN)/elastic \
  $(call stamp,elastic,PARAMS DEFAULT_ELASTIC ELASTIC_OPTS)
	$(call timed,elastic-$*,'$(BIN)/elastic' matrix --level $* --metric elastic $(DEFAULT_ELASTIC) $(ELASTIC_OPTS) \
	  --motions '$(OUT)/motions.jsonl' --keyframes '$(OUT)/keyframes.jsonl' -o '$@')

# GNU make prefers the pattern with the shorter stem, so dist-body-nc.csv
# comes here and not from dist-%.csv.
$(OUT)/dist-body-%.$(MATRIX_EXT): $(OUT)/motions.jsonl $(OUT)/keyframes.jsonl $(PARAMS) $(BIN)/elastic \
  $(call stamp,elastic,PARAMS DEFAULT_ELASTIC ELASTIC_OPTS)
	'$(BIN)/elastic' matrix --level body --metric $* $(DEFAULT_ELASTIC) $(ELASTIC_OPTS) \
	  --motions '$(OUT)/motions.jsonl' --keyframes '$(OUT)/keyframes.jsonl' -o '$@'

# indextree runs the same clustering level by level; this is the flat
# full-body partition, for a look at what the NN rule makes of the library.
$(OUT)/clusters.json: $(OUT)/dist-body.$(MATRIX_EXT) $(BIN)/nncluster $(call stamp,cluster,CLUSTER_OPTS)
	'$(BIN)/nncluster' $(CLUSTER_OPTS) -o '$@' '$<'

$(OUT)/index.json: $(MATRICES) $(OUT)/motions.jsonl $(OUT)/keyframes.jsonl $(BIN)/indextree \
  $(call stamp,index,PAPER PARAMS INDEX_OPTS)
	$(call timed,indextree,'$(BIN)/indextree' build $(DEFAULT_INDEX) $(PARAMS_OPT) $(INDEX_OPTS) --motions '$(OUT)/motions.jsonl' \
	  --keyframes '$(OUT)/keyframes.jsonl' --dist-dir '$(OUT)' -o '$@')

# Wall seconds from parse to index. Stages of one phase (the six matrices)
# overlap under -j, so a phase counts from its first start to its last end;
# when its stages ran in different make runs that span would include idle
# time, so a phase never counts more than the sum of its stages' durations.
$(OUT)/build_s.txt: $(OUT)/index.json
	@awk 'FNR == 1 { phase = FILENAME; sub(/.*\//, "", phase); sub(/-.*/, "", phase); \
	       d = $$2 - $$1; sum[phase] += d; \
	       if (!(phase in lo) || $$1 < lo[phase]) lo[phase] = $$1; \
	       if (!(phase in hi) || $$2 > hi[phase]) hi[phase] = $$2 } \
	     END { t = 0; for (p in sum) { span = hi[p] - lo[p]; t += (span < sum[p] ? span : sum[p]) } \
	           printf "%.3f\n", t }' \
	  '$(TIMES)/parse' '$(TIMES)/keyframe' $(LEVELS:%='$(TIMES)/elastic-%') '$(TIMES)/indextree' > '$@'
	@echo "build_s (parse → index, wall): $$(cat '$@') s"

# metrics.json is the target; pr.csv and pr.svg are written by the same run.
$(OUT)/metrics.json: $(OUT)/index.json $(OUT)/build_s.txt $(BASELINE_MATRICES) $(PEER_MATRIX) $(OUT)/keyframes-ace.jsonl $(OUT)/keyframes-ce.jsonl $(BIN)/retrieve \
  $(call stamp,eval,BASELINES PEER PARAMS EVAL_OPTS)
	'$(BIN)/retrieve' $(PARAMS_OPT) eval --index '$(OUT)/index.json' \
	  $(foreach b,$(BASELINES) $(PEER),--compare $(b)='$(OUT)/dist-body-$(b).$(MATRIX_EXT)') \
	  $(if $(BASELINES),--compare elastic='$(OUT)/dist-body.$(MATRIX_EXT)') \
	  --ace-keyframes '$(OUT)/keyframes-ace.jsonl' --ce-keyframes '$(OUT)/keyframes-ce.jsonl' \
	  --pr-csv '$(OUT)/pr.csv' --pr-svg '$(OUT)/pr.svg' \
	  --build-s "$$(cat '$(OUT)/build_s.txt')" $(EVAL_OPTS) -o '$@'

$(OUT)/result.svg: $(OUT)/index.json $(QUERY) $(BIN)/retrieve $(call stamp,result,QUERY TOP RENDER_OPTS)
	'$(BIN)/retrieve' render --index '$(OUT)/index.json' --top $(TOP) $(RENDER_OPTS) '$(QUERY)' -o '$@'

$(OUT)/strip.svg: $(QUERY) $(OUT)/index.json $(BIN)/retrieve $(call stamp,strip,QUERY RENDER_OPTS)
	'$(BIN)/retrieve' render --index '$(OUT)/index.json' --strip '$(QUERY)' $(RENDER_OPTS) -o '$@'

# Removes only what this Makefile makes (and the temporaries a killed
# stage left), never the folder itself.
clean:
	rm -f $(addprefix '$(OUT)'/,motions.jsonl keyframes.jsonl keyframes-ace.jsonl keyframes-ce.jsonl index.json \
	  build_s.txt clusters.json metrics.json pr.csv pr.svg result.svg strip.svg) $(MATRICES) $(BASELINE_MATRICES) \
	  $(PEER_MATRIX) $(addsuffix .params.json,$(MATRICES) $(BASELINE_MATRICES) $(PEER_MATRIX)) '$(OUT)'/.*.tmp \
	  $(addsuffix .ids.json,$(filter %.npy,$(MATRICES) $(BASELINE_MATRICES) $(PEER_MATRIX)))
	rm -rf '$(OUT)/paper' '$(OUT)/peer'
	rm -rf '$(TIMES)' '$(STAMPS)'
