# Computes every site's table, exposure and policy audit into the shared PostgreSQL database
# ahead of a rollout (`gustlimit tables`), so that each new replica loads them at start and is
# ready in seconds instead of computing them (docs/operations.md, "Tables computed once").
#
# Run it with the image the Deployment is about to roll out, and the same ConfigMaps: what it
# keeps is under the identity of the site files, the fleet and the executable, so a replica of
# another image or other files computes its own rather than loading these. Then roll out:
#   kubectl delete job gustlimit-tables --ignore-not-found
#   kubectl apply -f deploy/kubernetes/job-tables.yaml
#   kubectl wait --for=condition=complete --timeout=30m job/gustlimit-tables
#   kubectl apply -f deploy/kubernetes/deployment.yaml
apiVersion: batch/v1
kind: Job
metadata:
  name: gustlimit-tables
  labels:
    app.kubernetes.io/name: gustlimit
    app.kubernetes.io/component: tables
spec:
  backoffLimit: 2
  # A rough-deck site's table takes minutes; a Job that runs longer has gone wrong.
  activeDeadlineSeconds: 3600
  ttlSecondsAfterFinished: 86400
  template:
    metadata:
      labels:
        app.kubernetes.io/name: gustlimit
        app.kubernetes.io/component: tables
    spec:
      automountServiceAccountToken: false
      restartPolicy: Never
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: tables
          image: gustlimit:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["tables", "--config", "/etc/gustlimit/config.toml"]
          env:
            - name: GUSTLIMIT_LOG__FORMAT
              value: json
            - name: GUSTLIMIT_FLEET__DIR
              value: /etc/gustlimit/vehicles
            - name: GUSTLIMIT_SITES__DIR
              value: /etc/gustlimit/sites
            - name: GUSTLIMIT_STORE__PATH
              value: ""
            # The Deployment's database (its Secret, deploy/kubernetes/deployment.yaml); not
            # optional here: without it there is nothing to compute into.
            - name: GUSTLIMIT_STORE__POSTGRES_URL
              valueFrom:
                secretKeyRef:
                  name: gustlimit-store
                  key: postgres_url
          # The tables run on every CPU the Job is given.
          resources:
            requests:
              cpu: "2"
              memory: 256Mi
            limits:
              cpu: "4"
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          volumeMounts:
            - name: vehicles
              mountPath: /etc/gustlimit/vehicles
              readOnly: true
            - name: sites
              mountPath: /etc/gustlimit/sites
              readOnly: true
      volumes:
        - name: vehicles
          configMap:
            name: gustlimit-vehicles
        - name: sites
          configMap:
            name: gustlimit-sites
