# `xtask regress` split over SHARDS pods: an Indexed Job whose pod I runs shard I/SHARDS and
# writes /results/shard-I.json (and its journal, so a restarted pod resumes). Apply, wait, then
# apply regress-merge.yaml:
#   kubectl apply -f deploy/kubernetes/results-volume.yaml
#   kubectl apply -f deploy/kubernetes/regress-shards.yaml
#   kubectl wait --for=condition=complete --timeout=24h job/autolfd-regress-shards
#   kubectl apply -f deploy/kubernetes/regress-merge.yaml
# Keep `completions`, `parallelism` and SHARDS equal. REGRESS_ARGS picks the set and suite
# (the suite file must be in the image or on the volume).
apiVersion: batch/v1
kind: Job
metadata:
  name: autolfd-regress-shards
spec:
  completionMode: Indexed
  completions: 4
  parallelism: 4
  backoffLimitPerIndex: 2
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: autolfd:latest
          env:
            - name: SHARDS
              value: "4"
            - name: REGRESS_ARGS
              value: "--full"
          resources:
            requests: { cpu: "2", memory: 2Gi }
          command: ["/bin/sh", "-c"]
          args:
            - xtask regress $REGRESS_ARGS --shard $JOB_COMPLETION_INDEX/$SHARDS --json /results/shard-$JOB_COMPLETION_INDEX.json --journal /results/shard-$JOB_COMPLETION_INDEX.jsonl
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: autolfd-results }
