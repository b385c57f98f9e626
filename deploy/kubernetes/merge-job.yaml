# Joins the four shards of suite-job.yaml into one report (/reports/merged); the Job fails when
# a script's verdict failed.
apiVersion: batch/v1
kind: Job
metadata:
  name: hri-bench-merge
spec:
  backoffLimit: 0
  template:
    spec:
      restartPolicy: Never
      containers:
        - name: merge
          image: hri-bench:latest
          command: ["hri-bench"]
          args: ["merge", "/reports/shard-1", "/reports/shard-2", "/reports/shard-3", "/reports/shard-4", "--out", "/reports/merged"]
          volumeMounts:
            - {name: reports, mountPath: /reports}
      volumes:
        - name: reports
          persistentVolumeClaim: {claimName: hri-bench-reports}
