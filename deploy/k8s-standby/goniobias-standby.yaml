---
# The standby StatefulSet of deploy/k8s-standby: one standby pod per shard of the base StatefulSet
# goniobias (same replicas, same --shard-count; pod goniobias-standby-K serves shard K). Kept in
# step with ../k8s/goniobias.yaml by tests/deploy/check_deploy.py (k8s check): everything but the
# names, the component label, the ownership flags and the anti-affinity must be the same.
apiVersion: apps/v1
kind: StatefulSet
metadata:
  name: goniobias-standby
  labels:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: standby
    app.kubernetes.io/part-of: goniobias
spec:
  serviceName: goniobias-standby
  replicas: 3
  # Shards are independent: start and replace them all at once, not one after another.
  podManagementPolicy: Parallel
  updateStrategy:
    type: RollingUpdate
  selector:
    matchLabels:
      app.kubernetes.io/name: goniobias
      app.kubernetes.io/component: standby
  template:
    metadata:
      labels:
        app.kubernetes.io/name: goniobias
        app.kubernetes.io/component: standby
        app.kubernetes.io/part-of: goniobias
    spec:
      automountServiceAccountToken: false
      enableServiceLinks: false
      # serve drains on SIGTERM (final estimates, final status, bounded wait for acks).
      terminationGracePeriodSeconds: 30
      securityContext:
        runAsNonRoot: true
        runAsUser: 10001
        runAsGroup: 10001
        seccompProfile:
          type: RuntimeDefault
      # Not on the node that runs the primary of the same shard (same pod index), so one node
      # failure does not take both; preferred, so a one-node cluster still schedules it.
      # matchLabelKeys needs Kubernetes >= 1.31 (beta, on by default); older API servers drop
      # the field, and the rule then spreads the standbys away from every primary.
      affinity:
        podAntiAffinity:
          preferredDuringSchedulingIgnoredDuringExecution:
            - weight: 100
              podAffinityTerm:
                topologyKey: kubernetes.io/hostname
                labelSelector:
                  matchLabels:
                    app.kubernetes.io/name: goniobias
                    app.kubernetes.io/component: estimator
                matchLabelKeys:
                  - apps.kubernetes.io/pod-index
      topologySpreadConstraints:
        - maxSkew: 1
          topologyKey: kubernetes.io/hostname
          whenUnsatisfiable: ScheduleAnyway
          labelSelector:
            matchLabels:
              app.kubernetes.io/name: goniobias
              app.kubernetes.io/component: standby
      containers:
        - name: goniobias
          image: goniobias:dev
          imagePullPolicy: IfNotPresent
          # The image's ENTRYPOINT is goniobias; $(VAR) is expanded by the kubelet, no shell.
          args:
            - serve
            - --config
            - /etc/goniobias/goniobias.json
            - --shard-index
            - $(SHARD_INDEX)
            - --shard-count
            - "3"
            - --service-name
            - $(POD_NAME)
            # The standby of shard K: EXCLUSIVE at the lower strength; readers take its estimates
            # only while primary goniobias-K is not alive (fail-over after the liveliness lease).
            - --exclusive-ownership
            - --ownership-strength
            - "10"
            - --warmup-ms
            - "20000"
          env:
            - name: SHARD_INDEX
              valueFrom:
                fieldRef:
                  fieldPath: metadata.labels['apps.kubernetes.io/pod-index']
            - name: POD_NAME
              valueFrom:
                fieldRef:
                  fieldPath: metadata.name
            - name: ROS_DISCOVERY_SERVER
              value: goniobias-discovery:11811
            - name: GONIOBIAS_QOS_FILE
              value: /etc/goniobias/qos.xml
          ports:
            - name: http
              containerPort: 8080
              protocol: TCP
          startupProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 2
            timeoutSeconds: 2
            failureThreshold: 30
          livenessProbe:
            httpGet:
              path: /healthz
              port: http
            periodSeconds: 10
            timeoutSeconds: 3
            failureThreshold: 3
          # /readyz: 503 with a reason while the pod has no DDS peer (discovery server or
          # publisher), a worker stopped, queues are 90 % full, or it is draining; /healthz (the
          # liveness probe above) stays 200 then, since a restart would not help.
          readinessProbe:
            httpGet:
              path: /readyz
              port: http
            periodSeconds: 5
            timeoutSeconds: 2
            failureThreshold: 2
          # Starting point; docs/deploy.md "Sizing" replaces it with figures from bench/.
          # pool.workers in the config (2) matches the CPU limit.
          resources:
            requests:
              cpu: "1"
              memory: 256Mi
            limits:
              cpu: "2"
              memory: 1Gi
          securityContext:
            runAsNonRoot: true
            runAsUser: 10001
            runAsGroup: 10001
            allowPrivilegeEscalation: false
            readOnlyRootFilesystem: true
            capabilities:
              drop: ["ALL"]
            seccompProfile:
              type: RuntimeDefault
          volumeMounts:
            - name: config
              mountPath: /etc/goniobias
              readOnly: true
            - name: tmp
              mountPath: /tmp
            - name: state
              mountPath: /var/lib/goniobias
      volumes:
        - name: config
          configMap:
            name: goniobias-config
            items:
              - key: goniobias.json
                path: goniobias.json
              - key: qos.xml
                path: qos.xml
        - name: tmp
          emptyDir:
            sizeLimit: 16Mi
        - name: state
          emptyDir:
            sizeLimit: 128Mi
---
# Headless governing Service of the standbys (DNS goniobias-standby-K.goniobias-standby); its
# annotations let Prometheus scrape the standbys' /metrics as well.
apiVersion: v1
kind: Service
metadata:
  name: goniobias-standby
  labels:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: standby
    app.kubernetes.io/part-of: goniobias
  annotations:
    prometheus.io/scrape: "true"
    prometheus.io/port: "8080"
    prometheus.io/path: /metrics
spec:
  clusterIP: None
  selector:
    app.kubernetes.io/name: goniobias
    app.kubernetes.io/component: standby
  ports:
    - name: http
      port: 8080
      targetPort: http
      protocol: TCP
