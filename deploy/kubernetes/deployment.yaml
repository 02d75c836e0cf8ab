# gustlimit as a Deployment: replicas that keep no state of their own (a live token travels with
# each call; the system of record, when configured, is the shared PostgreSQL database), so
# it scales by running more copies behind the Service. A replica loads the sites' tables the
# database keeps (job-tables.yaml computes them ahead of a rollout) and computes only the rest. Image: build it from the Dockerfile and
# push it where the cluster pulls from; `gustlimit:0.1.0` is a placeholder.
apiVersion: apps/v1
kind: Deployment
metadata:
  name: gustlimit
  labels:
    app.kubernetes.io/name: gustlimit
spec:
  replicas: 2
  selector:
    matchLabels:
      app.kubernetes.io/name: gustlimit
  template:
    metadata:
      labels:
        app.kubernetes.io/name: gustlimit
    spec:
      automountServiceAccountToken: false
      # After SIGTERM the service answers /readyz 503 for server.readiness_grace_s (1 s) and
      # drains for server.shutdown_drain_s (30 s): the pod gets both and a margin.
      terminationGracePeriodSeconds: 40
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      containers:
        - name: gustlimit
          image: gustlimit:0.1.0
          imagePullPolicy: IfNotPresent
          args: ["serve", "--config", "/etc/gustlimit/config.toml"]
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          env:
            - name: GUSTLIMIT_LOG__FORMAT
              value: json
            - name: GUSTLIMIT_FLEET__DIR
              value: /etc/gustlimit/vehicles
            - name: GUSTLIMIT_SITES__DIR
              value: /etc/gustlimit/sites
            # The system of record: replicas share one PostgreSQL database, its URL from a
            # Secret made once (never committed), e.g.
            #   kubectl create secret generic gustlimit-store \
            #     --from-literal=postgres_url='postgres://gustlimit:…@db:5432/gustlimit'
            # Without that Secret the replicas keep none (no SQLite file: each would see only the
            # readings the Service sent it, and post from sparse readings), and its routes answer
            # 503 (docs/operations.md).
            - name: GUSTLIMIT_STORE__PATH
              value: ""
            - name: GUSTLIMIT_STORE__POSTGRES_URL
              valueFrom:
                secretKeyRef:
                  name: gustlimit-store
                  key: postgres_url
                  optional: true
            # Every replica shares the key of the live state tokens (a token issued by one is
            # taken by the others): a Secret made once, never committed, e.g.
            #   kubectl create secret generic gustlimit-state-key \
            #     --from-literal=state_key="$(openssl rand -hex 32)"
            - name: GUSTLIMIT_SITES__STATE_KEY
              valueFrom:
                secretKeyRef:
                  name: gustlimit-state-key
                  key: state_key
            # Behind the Service and an ingress every connection comes from a proxy: the bound
            # per client is the ingress's (e.g. ingress-nginx's limit-connections annotation).
            - name: GUSTLIMIT_SERVER__MAX_CONNECTIONS_PER_CLIENT
              value: "0"
          # The solver pool sizes itself to the CPUs it sees; the request keeps one core for it
          # and the limit allows a burst to two. The cache is bounded by cache.max_bytes (64 MiB)
          # and answers in flight by server.max_answer_bytes_in_flight (128 MiB).
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 512Mi
          securityContext:
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            failureThreshold: 15
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 3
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
