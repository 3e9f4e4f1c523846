# Merges the shards' JSON into one report and checks the floors (the Job fails if a rate is
# below its floor). Run after regress-shards.yaml has completed; REGRESS_ARGS as there.
apiVersion: batch/v1
kind: Job
metadata:
  name: autolfd-regress-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: autolfd:latest
          env:
            - name: REGRESS_ARGS
              value: "--full"
          command: ["/bin/sh", "-c"]
          args:
            - xtask regress $REGRESS_ARGS --merge /results/shard-*.json --json /results/merged.json --markdown /results/report.md
          volumeMounts:
            - { name: results, mountPath: /results }
      volumes:
        - name: results
          persistentVolumeClaim: { claimName: autolfd-results }
