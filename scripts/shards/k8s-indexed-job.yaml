# Distance matrix as a Kubernetes Indexed Job: completions = N shards, each
# pod computes rows block JOB_COMPLETION_INDEX (0-based, as `--shard I/N`
# expects) into a shared volume; a second Job (the second document below)
# waits for all N shard files and merges them.
#
#   kubectl apply -f scripts/shards/k8s-indexed-job.yaml
#   kubectl wait --for=condition=complete job/elastic-merge --timeout=2h
#
# Shard files appear only when complete (elastic writes to a temporary file
# and renames it), so "all N files exist" means "all shards are done".
# The image must contain the `elastic` binary; the PersistentVolumeClaim
# `motion-index-data` holds motions.jsonl and keyframes.jsonl under /data
# and receives the output. Change N in both `completions` and the `N`
# variable together.
apiVersion: batch/v1
kind: Job
metadata:
  name: elastic-matrix
spec:
  completionMode: Indexed
  completions: 16          # N
  parallelism: 8           # pods at once
  backoffLimit: 3          # a failed shard is retried; its output is atomic
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: elastic
          image: motion-index:latest
          env:
            - name: N
              value: "16"
            - name: LEVEL
              value: body
            - name: METRIC
              value: elastic
          resources:
            requests: {cpu: "4", memory: 2Gi}
          command: ["sh", "-c"]
          # JOB_COMPLETION_INDEX is set by Kubernetes for Indexed Jobs.
          args:
            - >-
              mkdir -p /data/parts &&
              elastic matrix --level "$LEVEL" --metric "$METRIC"
              --motions /data/motions.jsonl --keyframes /data/keyframes.jsonl
              --shard "$JOB_COMPLETION_INDEX/$N" -j 4
              -o "/data/parts/dist-$LEVEL.part-$JOB_COMPLETION_INDEX.csv"
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: motion-index-data}
---
# Merge: waits for the N shards, then writes exactly the bytes of an
# unsharded run (merge refuses gaps, overlaps, or shards with different
# headers or parameters, exit 2).
apiVersion: batch/v1
kind: Job
metadata:
  name: elastic-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: motion-index:latest
          env:
            - name: N
              value: "16"
            - name: LEVEL
              value: body
          command: ["sh", "-c"]
          args:
            - >-
              until [ "$(ls /data/parts/dist-$LEVEL.part-*.csv 2>/dev/null | wc -l)" -ge "$N" ]; do sleep 10; done &&
              elastic merge -o "/data/dist-$LEVEL.csv" /data/parts/dist-$LEVEL.part-*.csv
          volumeMounts:
            - {name: data, mountPath: /data}
      volumes:
        - name: data
          persistentVolumeClaim: {claimName: motion-index-data}
