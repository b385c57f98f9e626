# The regression suites as a Kubernetes Indexed Job: pod K (JOB_COMPLETION_INDEX = K - 1) runs
# shard K/4 into a shared volume; then merge-job.yaml joins them (docs/deploy.md).
apiVersion: batch/v1
kind: Job
metadata:
  name: hri-bench-suite
spec:
  completions: 4
  parallelism: 4
  completionMode: Indexed
  backoffLimitPerIndex: 1
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: shard
          image: hri-bench:latest
          command: ["/bin/sh", "-c"]
          # A failed verdict still leaves the shard's report: the merge gives the verdict.
          args:
            - >-
              k=$((JOB_COMPLETION_INDEX + 1));
              hri-bench test --shard "$k/4" --report "/reports/shard-$k"
              || test -f "/reports/shard-$k/report.json"
          resources:
            requests: {cpu: "2", memory: 4Gi}
          volumeMounts:
            - {name: reports, mountPath: /reports}
      volumes:
        - name: reports
          persistentVolumeClaim: {claimName: hri-bench-reports}
