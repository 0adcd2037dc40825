openapi: 3.0.3
info:
  title: sanrld
  version: 0.1.0
  description: |
    The REST and WebSocket interface of `sanrld`, the daemon that hosts SAN-RL agents
    (spreading activation networks with reinforcement learning; see docs/algorithm.md,
    docs/navigation-world.md and ARCHITECTURE.md in the repository). One version: every path is under `/v1`
    except `/metrics`.

    ## Conventions
    - **JSON everywhere.** Request and response bodies are `application/json` (UTF-8),
      except `/metrics` (Prometheus text) and the WebSocket upgrade of `/stream`.
    - **Errors** are always `{"error":{"code":…,"message":…,"path"?:…}}` (schema `Error`).
      `code` by status: 400 `invalid_json` (the body does not parse) or `bad_request`
      (anything else), 401 `unauthorized`, 404 `not_found`, 405 `method_not_allowed` (with an
      `Allow` header), 409 `conflict`, 413 `payload_too_large`, 415 `unsupported_media_type`,
      422 `invalid_document`, 426 `upgrade_required`, 431 `header_too_large` (the request line
      and headers over 8 KiB), 500 `internal`, 503 `unavailable`
      (shutting down). `message` is for people; `path`, when present, is a JSON path such as
      `modules[1].pre[0]` or `params.gamma` that names the offending value (`(document)`
      for the whole body).
    - **Authentication** (scheme `bearerAuth`) is optional. With a token configured
      (`sanrld --token-file FILE`), every request that changes state (POST, PUT, DELETE)
      must carry `Authorization: Bearer <token>`, else 401. GET requests, the WebSocket
      stream and `/metrics` never need it. Without a token configured nothing needs it.
    - **Limits.** A body over 1 MiB (1,048,576 bytes) is answered 413 without being read
      further. A request with a body whose `Content-Type` is not `application/json`
      (parameters such as `; charset=utf-8` are allowed) is answered 415.
    - **Validation.** Malformed JSON, a value of the wrong type, an unknown field or a value
      out of range (body or query) is 400 (with `path` where one value is at fault). A key
      given twice in one object, and nesting deeper than 256 levels, are malformed JSON here
      (400 `invalid_json`, `path` the key): JSON lets a parser keep either value. So is a
      query parameter that a `/v1` route does not take, or one given twice, on every `/v1`
      route (`path`: the parameter). A network or map *document* that is valid JSON but breaks the document rules
      (docs/algorithm.md §1, docs/navigation-world.md; including its unknown keys and wrong types) is 422 with
      `path`. An unknown agent, network, map or run is 404, as is any unknown route. A
      request that is valid but conflicts with the current state (a name that exists, an
      active run) is 409.
    - **Order of checks.** The body size is checked while it is read (413), then the token
      (401), the media type (415) and the JSON syntax (400 `invalid_json`); then the
      operation's own checks (the agent of the URL, the body's fields, referenced networks
      and maps, conflicts). A request that is answered with an error never changes state.
    - Timestamps are RFC 3339 UTC strings with milliseconds, e.g. `2024-05-01T12:00:00.000Z`.
    - Names of networks, maps, conditions, modules and goals are 1 to 128 characters of
      letters, digits, `_`, `-` and `.`, not only dots (`.` and `..` are not names).
servers:
  - url: http://127.0.0.1:8080
    description: The default listen address binds to loopback only.
tags:
  - name: daemon
    description: Health and metrics.
  - name: networks
    description: Spreading activation networks (read-only once stored).
  - name: maps
    description: Maps of the navigation world (read-only once stored).
  - name: agents
    description: 'Agents: a network, a learner, a world, priorities and a Q-table.'
  - name: runs
    description: Training and test runs.
  - name: results
    description: Episodes, Q-table and policy.
  - name: stream
    description: Live WebSocket frames.
security:
  - {}
  - bearerAuth: []
paths:
  /v1/health:
    get:
      tags: [daemon]
      operationId: getHealth
      summary: Liveness and version
      security: []
      responses:
        '200':
          description: The daemon is up.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
              example:
                status: ok
                version: 0.1.0
                agents: 2
                active_runs: 1
                database: ok
  /v1/health/live:
    get:
      tags: [daemon]
      operationId: getLiveness
      summary: Liveness (for a Kubernetes livenessProbe)
      description: |
        200 whenever the process serves HTTP, also while its database is unreachable and while
        it is stopping: an outage of the database must not have every replica restarted.
      security: []
      responses:
        '200':
          description: The process serves.
          content:
            application/json:
              schema:
                type: object
                required: [status]
                properties:
                  status:
                    type: string
                    enum: [ok]
  /v1/health/ready:
    get:
      tags: [daemon]
      operationId: getReadiness
      summary: Readiness (for a Kubernetes readinessProbe, or a load balancer)
      description: |
        200 when the daemon can serve requests that need its database; 503 while the database
        is unreachable (the daemon reconnects by itself, with backoff) or once a shutdown has
        begun, so that a load balancer sends requests to another replica meanwhile.
      security: []
      responses:
        '200':
          description: Ready.
          content:
            application/json:
              schema:
                type: object
                required: [status, database]
                properties:
                  status:
                    type: string
                    enum: [ready]
                  database:
                    type: string
                    enum: [ok]
        '503':
          $ref: '#/components/responses/Unavailable'
  /v1/networks:
    get:
      tags: [networks]
      operationId: listNetworks
      summary: All networks, built-in ones first
      security: []
      responses:
        '200':
          description: Every network, each as its completed document.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/NetworkList'
    post:
      tags: [networks]
      operationId: createNetwork
      summary: Store a network document
      description: |
        Validates the document (docs/algorithm.md §1) and stores it completed: every module's
        `del` is present and holds the negations of its `add` (and `add` the negations of its
        `del`), every goal has its `priority` (default 1.0) and `params` has all seven keys
        (defaults π 20, θ 45, φ 20, ζ 70, δ 50, ω 20, θ decay 0.9). A stored network is
        replaced with PUT while no agent uses it. The names `validate`, `spread` and `policy`
        are reserved (422 at `name`): they are the designer's routes beside this one.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/NetworkDocument'
            example:
              name: nav2
              conditions: [AtTarget, Enemy]
              modules:
                - name: GoToTarget
                  pre: ['!AtTarget']
                  add: [AtTarget]
                - name: Hide
                  pre: [Enemy]
                  add: ['!Enemy']
              goals:
                - name: reach_target
                  literal: AtTarget
                - name: stay_safe
                  literal: '!Enemy'
                  priority: 1.0
      responses:
        '201':
          description: Stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/NetworkEntry'
        '400':
          $ref: '#/components/responses/BadRequest'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '409':
          description: A network of that name exists (built-in names included).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: conflict
                  message: network "navigation" already exists
                  path: name
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/InvalidDocument'
  /v1/networks/validate:
    post:
      tags: [networks]
      operationId: validateNetwork
      summary: Check a network document as creating it would, storing nothing
      description: |
        The daemon's own validator, for the network designer's live validation: the same checks
        and the same errors as `POST /v1/networks`, the first error with its `path`
        (`modules[1].pre[0]: unknown condition "Enemi"`). Nothing is stored, so no token is
        needed. A valid network is answered with the network as it would be stored. It is
        worked out off the network threads, as spreading is.
      security: []
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/NetworkDocument'
      responses:
        '200':
          description: The network is valid.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/NetworkValid'
        '400':
          $ref: '#/components/responses/BadRequest'
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/InvalidDocument'
  /v1/networks/spread:
    post:
      tags: [networks]
      operationId: spreadNetwork
      summary: Spreading cycles from rest, as `sanrl spread` prints them
      description: |
        K spreading cycles from rest (no value function, ε 0) in one state under the given
        priorities, answered with exactly the bytes `sanrl spread` prints for the same inputs:
        each cycle's activations after step 8, the threshold θ it was checked against, and the
        module selected in it (null if none). A literal `C=0.7` gives a truth and takes the
        truth-valued spreading, as `--state` does. The network is a stored network's name or a
        whole document (checked as `POST /v1/networks` checks it; an error's path is under
        `network.`). Nothing is stored, so no token is needed; the work runs off the network
        threads, as `GET /v1/agents/{id}/policy` does. One answer holds at most 1,000,000
        activations (cycles × modules; 400 at `cycles` beyond), and a shutdown ends it (503).
      security: []
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/SpreadRequest'
            example:
              network: navigation
              state: [Enemy]
              priorities: {reach_target: 1.1}
              cycles: 12
      responses:
        '200':
          description: The cycles.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/SpreadTrace'
        '400':
          $ref: '#/components/responses/BadRequest'
        '404':
          $ref: '#/components/responses/NotFound'
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/InvalidDocument'
        '503':
          $ref: '#/components/responses/Unavailable'
  /v1/networks/policy:
    post:
      tags: [networks]
      operationId: networkPolicyAtRest
      summary: The module a network chooses from rest in every state, without values
      description: |
        For each state (all 2^n, or the first 1,024 when n > 10, in binary order with the
        first condition as the lowest bit, from `[]`), the module chosen from rest under the
        given priorities with no value function (ε 0), the cycles it took and the modules
        executable there. `selected` is null when nothing is executable, or when something is
        but none reached θ within `cycle_bound` cycles: the designer warns about those states.
        Ties are broken by an RNG seeded with `seed` (default 0). The list ends after 5 s of
        work (a large network's decisions take up to 1,000 cycles each): `complete` says whether
        it holds every one of the 2^n states.
      security: []
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/NetworkPolicyRequest'
      responses:
        '200':
          description: The policy at rest.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/NetworkPolicy'
        '400':
          $ref: '#/components/responses/BadRequest'
        '404':
          $ref: '#/components/responses/NotFound'
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/InvalidDocument'
        '503':
          $ref: '#/components/responses/Unavailable'
  /v1/networks/{name}:
    parameters:
      - $ref: '#/components/parameters/NetworkName'
    get:
      tags: [networks]
      operationId: getNetwork
      summary: One network
      security: []
      responses:
        '200':
          description: The network.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/NetworkEntry'
              example:
                name: navigation
                builtin: true
                network:
                  name: navigation
                  conditions: [AtTarget, Enemy]
                  modules:
                    - name: GoToTarget
                      pre: ['!AtTarget']
                      add: [AtTarget]
                      del: ['!AtTarget']
                    - name: Hide
                      pre: [Enemy]
                      add: ['!Enemy']
                      del: [Enemy]
                  goals:
                    - name: reach_target
                      literal: AtTarget
                      priority: 1.0
                    - name: stay_safe
                      literal: '!Enemy'
                      priority: 1.0
                  params:
                    pi: 20
                    theta: 45
                    phi: 20
                    zeta: 70
                    delta: 50
                    omega: 20
                    theta_decay: 0.9
                    executability: 0.5
                    truth_step: 0.25
                    decision_period: 2.0
        '404':
          $ref: '#/components/responses/NotFound'
    put:
      tags: [networks]
      operationId: replaceNetwork
      summary: Replace a stored network while no agent uses it
      description: |
        Validates the document as `POST /v1/networks` does and replaces the stored one. An
        agent holds its network's document from its creation on, so a network some agent uses
        is not changed: 409, naming an agent (delete its agents first, or save a copy under
        another name). A built-in network is 409 too. The document's `name` must be the path's
        (422 at `name`). The check and the write are one transaction: no agent can be created
        on the network between them.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/NetworkDocument'
      responses:
        '200':
          description: Replaced.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/NetworkEntry'
        '400':
          $ref: '#/components/responses/BadRequest'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        '409':
          description: Built in, or used by an agent.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: conflict
                  message: 'agent 3 uses network "mine": delete its agents first, or save a copy under another name'
                  path: name
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/InvalidDocument'
  /v1/maps:
    get:
      tags: [maps]
      operationId: listMaps
      summary: All maps, built-in ones (`paper`, `fig6`, `ambush`, `lookout`) first
      security: []
      responses:
        '200':
          description: Every map, each as its completed document.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/MapList'
    post:
      tags: [maps]
      operationId: createMap
      summary: Store a map document
      description: |
        Validates the map (docs/navigation-world.md; `sim/map.hpp`) and stores it completed with every
        default filled in. Besides the per-field ranges, a map is rejected (422) when `tick`
        exceeds `time_limit` (path `tick`), when the start is already within `target_radius`
        of the target (path `start`), or when GoToTarget cannot reach the target within
        `time_limit` even without enemies (path `time_limit`). Maps are read-only once stored.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/MapDocument'
            example:
              name: corridor
              start: {x: 0, y: 0}
              target: {x: 30, y: 0}
              enemies:
                - position: {x: 15, y: 1}
      responses:
        '201':
          description: Stored.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/MapEntry'
        '400':
          $ref: '#/components/responses/BadRequest'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '409':
          description: A map of that name exists (built-in names included).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: conflict
                  message: map "paper" already exists
                  path: name
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/InvalidDocument'
  /v1/maps/{name}:
    parameters:
      - $ref: '#/components/parameters/MapName'
    get:
      tags: [maps]
      operationId: getMap
      summary: One map
      security: []
      responses:
        '200':
          description: The map.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/MapEntry'
              example:
                name: paper
                builtin: true
                map:
                  name: paper
                  start: {x: 0, y: 0}
                  heading: 0
                  target: {x: 20, y: 0}
                  target_radius: 0.5
                  enemies:
                    - position: {x: 10, y: 0}
                      fire_range: 6.0
                      fire_interval: 2.0
                      hit_k: 1.0
                      hit_p_max: 0.2
                  robot:
                    speed: 2.5
                    max_turn_rate: 180
                    sensor_range: 6.5
                    hit_damage: 0.6
                    hit_slowdown: 0.8
                    hide_beta: 24
                  tick: 0.05
                  time_limit: 60
                  idle_time: 1.0
        '404':
          $ref: '#/components/responses/NotFound'
  /v1/agents:
    get:
      tags: [agents]
      operationId: listAgents
      summary: The agents, by id
      security: []
      parameters:
        - $ref: '#/components/parameters/Offset'
        - $ref: '#/components/parameters/Limit'
      responses:
        '200':
          description: |
            `total` counts every agent the daemon hosts; `items` is the page
            `[offset, offset + limit)` of them in id order (empty past the end). A page costs
            the same whatever the number of agents.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/AgentList'
        '400':
          $ref: '#/components/responses/BadRequest'
    post:
      tags: [agents]
      operationId: createAgent
      summary: Create an agent
      description: |
        Creates an agent of a stored network, with an empty Q-table and no episodes. The
        network's goal priorities are the starting point; `priorities` overrides some of them
        (unknown goal names are 400). `params` overrides the learner defaults (γ 0.9, α 0.1,
        ε 0.1) and the network's spreading parameters; the agent shows every effective value.
        Without `seed` the daemon draws one and shows it.

        404 when `network` or the world's `map` is unknown. 422 with path `world` when the
        network cannot run in the world: every condition must be one the world senses and
        every module one of its behaviours (the sim world senses `AtTarget` and `Enemy` and
        runs `GoToTarget` and `Hide`); the message names what is missing. A robot world
        (`RobotWorld`) opens its link to the robot at once; the agent's `link` shows its state.
        Bad robot settings are 400 naming the field (`world.topics.odom.type`).
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/CreateAgentRequest'
            example:
              name: scout
              network: navigation
              learner: san-rl
              world:
                kind: sim
                map: paper
              params:
                epsilon: 0.1
              seed: 7
      responses:
        '201':
          description: Created.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Agent'
        '400':
          $ref: '#/components/responses/BadRequest'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          description: The network or the map named in the body is unknown.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: not_found
                  message: no map "papr"
                  path: world.map
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/WorldMismatch'
  /v1/agents/{id}:
    parameters:
      - $ref: '#/components/parameters/AgentId'
    get:
      tags: [agents]
      operationId: getAgent
      summary: One agent
      security: []
      responses:
        '200':
          description: The agent.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Agent'
              example:
                id: 1
                name: scout
                network: navigation
                learner: san-rl
                world:
                  kind: sim
                  map: paper
                params:
                  gamma: 0.9
                  alpha: 0.1
                  epsilon: 0.1
                  pi: 20
                  theta: 45
                  phi: 20
                  zeta: 70
                  delta: 50
                  omega: 20
                  theta_decay: 0.9
                  executability: 0.5
                  truth_step: 0.25
                  decision_period: 2.0
                seed: 7
                priorities:
                  reach_target: 1.0
                  stay_safe: 1.0
                episodes: 120
                run:
                  id: 3
                  agent_id: 1
                  mode: train
                  pace: max
                  episodes: 200
                  completed: 120
                  status: running
                  error: ''
                  created_at: '2024-05-01T12:00:00.000Z'
                  finished_at: ''
                link: null
                created_at: '2024-05-01T11:59:00.000Z'
        '404':
          $ref: '#/components/responses/NotFound'
    delete:
      tags: [agents]
      operationId: deleteAgent
      summary: Delete an agent with its episodes, Q-table and runs
      description: |
        Refused (409) while the agent has an active (queued or running) run: cancel it first.
      responses:
        '204':
          description: Deleted.
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        '409':
          $ref: '#/components/responses/RunActive'
  /v1/agents/{id}/priorities:
    parameters:
      - $ref: '#/components/parameters/AgentId'
    get:
      tags: [agents]
      operationId: getPriorities
      summary: The agent's goal priorities
      security: []
      responses:
        '200':
          description: Every goal of the agent's network with its priority.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Priorities'
              example:
                reach_target: 1.0
                stay_safe: 1.0
        '404':
          $ref: '#/components/responses/NotFound'
    put:
      tags: [agents]
      operationId: updatePriorities
      summary: Change goal priorities, at any time
      description: |
        Partial: only the listed goals change (`{}` changes nothing). Each value must be a
        finite number >= 0; an unknown goal name is 400 with the goal name as `path`. The new
        set is stored and swapped into the agent at once: the next decision of a running
        episode uses it (no restart, no retraining), and a `priorities` frame goes to the
        agent's stream. The reward of an episode is combined with the priorities in force at
        its end (weights p / Σp; all equal when every priority is 0). The answer comes after
        the change is committed: at the default `sanrld --synchronous normal` it survives the
        daemon being killed, not the machine losing power; with `--synchronous full` it
        survives a power cut too. Concurrent changes are committed together.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/Priorities'
            example:
              reach_target: 1.1
      responses:
        '200':
          description: The full set after the change.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Priorities'
              example:
                reach_target: 1.1
                stay_safe: 1.0
        '400':
          $ref: '#/components/responses/BadRequest'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
  /v1/agents/{id}/world:
    parameters:
      - $ref: '#/components/parameters/AgentId'
    put:
      tags: [agents]
      operationId: setWorld
      summary: Move the agent to another world
      description: |
        Replaces the agent's world; the Q-table and episodes stay (this is how a learned policy
        is transferred, e.g. from `paper` to `fig6`, or from the simulator to a robot). A robot
        world's link opens at once (the old one, if any, stops its robot and closes first);
        the answer shows every robot setting with its default filled in. 404 for an unknown
        map, 400 and 422 as for creation (paths are written as for creation: `world`,
        `world.kind`, `world.map`, `world.url`), 409 while a run is active.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/World'
            example:
              kind: robot
              url: ws://192.0.2.10:9090
              map: paper
      responses:
        '200':
          description: The agent in its new world.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Agent'
        '400':
          $ref: '#/components/responses/BadRequest'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        '409':
          $ref: '#/components/responses/RunActive'
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '422':
          $ref: '#/components/responses/WorldMismatch'
  /v1/agents/{id}/runs:
    parameters:
      - $ref: '#/components/parameters/AgentId'
    get:
      tags: [runs]
      operationId: listRuns
      summary: The agent's runs, newest first
      security: []
      parameters:
        - $ref: '#/components/parameters/Offset'
        - $ref: '#/components/parameters/Limit'
      responses:
        '200':
          description: |
            `total` counts every run of the agent (whatever its status, including runs that
            stored no episode); `items` is the page `[offset, offset + limit)` of them, the
            newest first (empty past the end).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/RunList'
              example:
                total: 2
                offset: 0
                limit: 100
                items:
                  - id: 5
                    agent_id: 1
                    mode: test
                    pace: realtime
                    episodes: 3
                    completed: 1
                    status: cancelled
                    error: ''
                    created_at: '2024-05-01T12:20:00.000Z'
                    finished_at: '2024-05-01T12:20:09.000Z'
                  - id: 4
                    agent_id: 1
                    mode: train
                    pace: max
                    episodes: 200
                    completed: 200
                    status: completed
                    error: ''
                    created_at: '2024-05-01T12:10:00.000Z'
                    finished_at: '2024-05-01T12:10:06.000Z'
        '400':
          $ref: '#/components/responses/BadRequest'
        '404':
          $ref: '#/components/responses/NotFound'
    post:
      tags: [runs]
      operationId: startRun
      summary: Start a training or test run
      description: |
        Queues a run of `episodes` episodes on the run pool and answers at once (202). `train`
        learns (ε-greedy, Q updated at the end of every episode); `test` runs greedily (ε = 0)
        and never changes the Q-table. `pace` `max` runs as fast as the machine allows;
        `realtime` keeps one second of simulated time to one second of wall-clock time, for
        watching. Each finished episode is stored with its Q-values in one transaction. 409
        when the agent already has an active (queued or running) run.

        A `test` run at pace `max` in a `sim` or `symbolic` world is split over the run
        pool's workers (docs/runs.md): each worker runs some of its episodes in a world of
        its own with a copy of the values, and the episodes are the same as when one worker
        runs them all. They are still stored, counted and streamed in index order (its `tick`
        and `decision` frames come from one worker at a time: whole episodes, not always in
        index order). Each episode runs with the priorities in
        effect when it is dispatched, in index order, for the whole episode; a priority change
        reaches the episodes dispatched after it. Training runs, realtime runs and runs in a
        robot's world run their episodes one after another on one worker.
      requestBody:
        required: true
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/RunRequest'
            example:
              mode: train
              episodes: 200
      responses:
        '202':
          description: Accepted; the run is queued (or already running).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Run'
              example:
                id: 4
                agent_id: 1
                mode: train
                pace: max
                episodes: 200
                completed: 0
                status: queued
                error: ''
                created_at: '2024-05-01T12:10:00.000Z'
                finished_at: ''
        '400':
          $ref: '#/components/responses/BadRequest'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
        '409':
          $ref: '#/components/responses/RunActive'
        '413':
          $ref: '#/components/responses/PayloadTooLarge'
        '415':
          $ref: '#/components/responses/UnsupportedMediaType'
        '503':
          description: The daemon is shutting down and takes no new runs.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: unavailable
                  message: the daemon is shutting down
  /v1/agents/{id}/runs/{run}:
    parameters:
      - $ref: '#/components/parameters/AgentId'
      - $ref: '#/components/parameters/RunId'
    get:
      tags: [runs]
      operationId: getRun
      summary: One run of the agent
      security: []
      responses:
        '200':
          description: The run.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Run'
        '404':
          $ref: '#/components/responses/NotFound'
    delete:
      tags: [runs]
      operationId: cancelRun
      summary: Cancel a run
      description: |
        A queued run becomes `cancelled` at once. A running run stops at its current episode,
        which is discarded (not stored, no Q update); the answer may still show `running`,
        and the run becomes `cancelled` moments later (a `run` frame tells when). A run that
        has already ended is answered as it is, unchanged. A split test run stops every
        worker's current episode the same way; what is stored is a prefix of its episodes
        (each index once, none after a discarded one), and `completed` counts it.
      responses:
        '202':
          description: Cancellation accepted; the run as it is now.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Run'
        '401':
          $ref: '#/components/responses/Unauthorized'
        '404':
          $ref: '#/components/responses/NotFound'
  /v1/agents/{id}/episodes:
    parameters:
      - $ref: '#/components/parameters/AgentId'
    get:
      tags: [results]
      operationId: listEpisodes
      summary: The agent's stored episodes, oldest first
      security: []
      parameters:
        - $ref: '#/components/parameters/EpisodeMode'
        - $ref: '#/components/parameters/Offset'
        - $ref: '#/components/parameters/Limit'
      responses:
        '200':
          description: |
            `total` counts every stored episode of the agent that matches `mode`; `items` is the
            page `[offset, offset + limit)` of them in index order (empty past the end).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/EpisodeList'
              example:
                total: 210
                offset: 0
                limit: 100
                items:
                  - index: 0
                    run_id: 3
                    mode: train
                    reward: -0.1625
                    components:
                      reach_target: -0.325
                      stay_safe: 0.0
                    outcome: reached
                    duration: 10.6
                    priorities:
                      reach_target: 1.0
                      stay_safe: 1.0
                    decisions: 4
                    wasted_decisions: 0
                    ticks: 212
        '400':
          $ref: '#/components/responses/BadRequest'
        '404':
          $ref: '#/components/responses/NotFound'
  /v1/agents/{id}/qtable:
    parameters:
      - $ref: '#/components/parameters/AgentId'
    get:
      tags: [results]
      operationId: getQTable
      summary: The agent's learned values
      security: []
      responses:
        '200':
          description: |
            The stored Q-table (always the one after the stored episodes). Only the
            (state, module) pairs learned so far are listed; an absent pair is 0. For a
            `san-rl-vector` agent each entry also has `values`, the per-goal Q_g(s, x) by goal
            name, and `value` is their combination Σ_g (p_g / Σp) Q_g(s, x) under the current
            `priorities`, which the table then shows with the goal names (`goals`).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/QTable'
              example:
                learner: san-rl
                modules: [GoToTarget, Hide]
                entries:
                  - state: []
                    module: GoToTarget
                    value: -0.19
                    visits: 187
                  - state: [Enemy]
                    module: Hide
                    value: -0.2
                    visits: 24
        '404':
          $ref: '#/components/responses/NotFound'
  /v1/agents/{id}/policy:
    parameters:
      - $ref: '#/components/parameters/AgentId'
    get:
      tags: [results]
      operationId: getPolicy
      summary: The greedy policy under the current priorities
      description: |
        For every state (all 2^n condition vectors of the network's n conditions, in binary
        order with the first condition as the lowest bit, starting from `[]`; for n > 10 only
        the states in the Q-table), the module the agent would choose greedily (ε = 0) from
        rest (all activations 0, θ at its initial value) under its current priorities and its
        stored Q-table. `module` is null when the SAN agent has no executable module in that
        state (the Q-learning baseline always names one). Exact ties are broken by an RNG of
        fixed seed, so the answer is reproducible.

        Its work is a decision in every state, so it grows with the network (seconds for
        thousands of modules): the daemon works it out off its network threads, which go on
        answering every other request meanwhile, at most `--max-policies` (256) taken at a time,
        worked out or waiting (then 503, busy).
      security: []
      responses:
        '200':
          description: The policy.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Policy'
              example:
                priorities:
                  reach_target: 1.1
                  stay_safe: 1.0
                policy:
                  - state: []
                    module: GoToTarget
                  - state: [AtTarget]
                    module: null
                  - state: [Enemy]
                    module: GoToTarget
                  - state: [AtTarget, Enemy]
                    module: Hide
        '404':
          $ref: '#/components/responses/NotFound'
        '503':
          description: |
            `--max-policies` are being worked out or waiting already (busy, with Retry-After), or the daemon is
            shutting down (it stops working out a policy between two states).
          headers:
            Retry-After:
              schema:
                type: integer
              description: Seconds to wait before trying again (when busy).
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: unavailable
                  message: "busy: 256 computed requests (policies, spreading, validation; --max-policies) are being worked out or waiting; try again shortly"
  /v1/agents/{id}/stream:
    parameters:
      - $ref: '#/components/parameters/AgentId'
    get:
      tags: [stream]
      operationId: openStream
      summary: Watch the agent live (WebSocket)
      description: |
        A WebSocket upgrade (RFC 6455). The server sends JSON text frames, one object each,
        with `type` and `agent_id` (schema `StreamFrame`); the client sends nothing (its
        messages are ignored; pings are answered). The query shapes what a client is sent;
        the defaults are what a dashboard needs (`tick_hz=30&decision_hz=10&episode_hz=10`,
        every type).

        - `tick`: the world after a control tick, at most `tick_hz` frames per wall-clock
          second, each the latest tick when it is sent.
        - `decision`: the agent's decisions, at most `decision_hz` a second (the latest
          winning); `decision_hz=all` sends every decision while the client keeps up (when it
          falls 64 behind, the latest 64).
        - `episode`: with `episode_hz=0`, every stored episode, one frame each (a cancelled
          episode sends none).
        - `episodes`: otherwise, the stored episodes in batches, at most `episode_hz` a second:
          the index range and count, the mean, min and max reward, the mean of each reward
          component, counts per outcome and per mode, and the last episode in full (schema
          `EpisodesFrame`). The first episode after a quiet spell goes at once, as a batch of
          one; a batch never spans two runs, and a run's episodes all arrive before the `run`
          frame of its end. A curve drawn from the batches' means is the per-episode curve,
          averaged.
        - `priorities`: after every change of the agent's priorities.
        - `run`: when a run of the agent is queued, starts, makes progress (at most 10 times a
          second) and ends.
        - `link`: when a robot world's link changes state (connecting, connected,
          disconnected with its error, closed).

        `types` chooses which of these a client gets (`episode` stands for both episode
        forms).

        A slow client is never waited for and not dropped: it is sent frames only as fast as
        it reads them, so its ticks and decisions are thinned (each is the latest when sent)
        and its episodes merge into coarser `episodes` batches, while `run`, `priorities` and
        `link` frames are never lost and come in order. It is closed only when it cannot take
        even those: when one of them has waited longer than the stream timeout
        (`sanrld --stream-timeout`, 10 s by default), or more than 4,096 of them or 1 MiB are
        waiting for it, it is sent a close frame with code 1013 (try again later) and the
        reason (it gets at least 5 s to take it); when a single write takes no data for the
        stream timeout (the client reads nothing at all), its connection is closed without one,
        since no frame can reach it (checked four times per timeout: within 1.25 times it).
        Both are counted in `sanrl_stream_clients_closed_total`. A slow client never slows an
        episode or another client. When the daemon stops, each client is sent what it is still
        owed (its run's last `run` frame, `interrupted`), then the close frame 1001 (going away),
        within 2 s; when its agent is deleted, what it is owed, then 1000 with the reason. A
        client's own messages are read and ignored; one over 4 KiB closes it (1009). A plain
        GET without the upgrade is 426.
      security: []
      parameters:
        - $ref: '#/components/parameters/StreamTypes'
        - $ref: '#/components/parameters/TickHz'
        - $ref: '#/components/parameters/DecisionHz'
        - $ref: '#/components/parameters/EpisodeHz'
        - name: Upgrade
          in: header
          required: true
          schema:
            type: string
            enum: [websocket]
        - name: Sec-WebSocket-Key
          in: header
          required: true
          schema:
            type: string
        - name: Sec-WebSocket-Version
          in: header
          required: true
          schema:
            type: string
            enum: ['13']
      x-websocket-frames:
        - $ref: '#/components/schemas/TickFrame'
        - $ref: '#/components/schemas/DecisionFrame'
        - $ref: '#/components/schemas/EpisodeFrame'
        - $ref: '#/components/schemas/EpisodesFrame'
        - $ref: '#/components/schemas/PrioritiesFrame'
        - $ref: '#/components/schemas/RunFrame'
        - $ref: '#/components/schemas/LinkFrame'
      responses:
        '101':
          description: Switching Protocols; frames of schema `StreamFrame` follow.
          headers:
            Upgrade:
              schema:
                type: string
                enum: [websocket]
            Connection:
              schema:
                type: string
                enum: [Upgrade]
            Sec-WebSocket-Accept:
              schema:
                type: string
        '400':
          description: |
            A query parameter is unknown, given twice, or out of range (a rate not 0 nor from
            0.01 to 60, `decision_hz` not that or `all`, `types` naming an unknown frame type);
            `path` names it.
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: bad_request
                  message: expected 0 (none) or a rate from 0.01 to 60 (per second)
                  path: episode_hz
        '404':
          $ref: '#/components/responses/NotFound'
        '426':
          description: 'A GET of the stream without a WebSocket upgrade, or an upgrade for a WebSocket version other than 13 (the answer then carries `Sec-WebSocket-Version: 13`).'
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Error'
              example:
                error:
                  code: upgrade_required
                  message: 'the stream is a WebSocket: send an Upgrade request'
  /metrics:
    get:
      tags: [daemon]
      operationId: getMetrics
      summary: Prometheus metrics
      description: |
        Prometheus text exposition format 0.0.4. The metrics:

        | name | type | labels | what |
        |---|---|---|---|
        | `sanrl_http_requests_total` | counter | `route`, `status` | HTTP requests answered; `route` is the route template (`/v1/agents/{id}`, or `unmatched`), `status` the status code |
        | `sanrl_http_request_duration_seconds` | histogram | `route` | time from a request's last byte read to its response queued |
        | `sanrl_episodes_total` | counter | `agent`, `mode` | episodes stored; `agent` is the agent id, `mode` `train` or `test` |
        | `sanrl_websocket_clients` | gauge | | open stream connections |
        | `sanrl_stream_frames_total` | counter | `type` | frames written to stream clients, by frame type (`episodes` for a batch) |
        | `sanrl_stream_clients_closed_total` | counter | `reason` | stream clients closed because they could not keep up: `slow` (a run, priorities or link frame waited longer than the stream timeout, or too many waited; sent a close frame) or `stalled` (a write took no data for the stream timeout) |
        | `sanrl_db_write_duration_seconds` | histogram | | duration of one SQLite write transaction |
        | `sanrl_bridge_frames_refused_total` | counter | `agent`, `kind` | frames from a robot the bridge refused: `malformed_frame` (not JSON, not an object, no string op, binary), `unknown_op`, `unsupported_op` (fragment, png, ...), `bad_message` (a message of the wrong shape), `stale_stamp` (odometry not newer than the last) |
        | `sanrl_bridge_connects_total` | counter | `agent` | connections made to robots |
        | `sanrl_bridge_command_latency_seconds` | histogram | | from an odometry message arriving to the command it led to leaving the bridge |
      security: []
      x-metrics:
        - name: sanrl_http_requests_total
          type: counter
          labels: [route, status]
        - name: sanrl_http_request_duration_seconds
          type: histogram
          labels: [route]
        - name: sanrl_episodes_total
          type: counter
          labels: [agent, mode]
        - name: sanrl_websocket_clients
          type: gauge
          labels: []
        - name: sanrl_stream_frames_total
          type: counter
          labels: [type]
        - name: sanrl_stream_clients_closed_total
          type: counter
          labels: [reason]
        - name: sanrl_db_write_duration_seconds
          type: histogram
          labels: []
        - name: sanrl_bridge_frames_refused_total
          type: counter
          labels: [agent, kind]
        - name: sanrl_bridge_connects_total
          type: counter
          labels: [agent]
        - name: sanrl_bridge_command_latency_seconds
          type: histogram
          labels: []
      responses:
        '200':
          description: The metrics.
          content:
            text/plain; version=0.0.4; charset=utf-8:
              schema:
                type: string
              example: |
                # HELP sanrl_websocket_clients Open stream connections.
                # TYPE sanrl_websocket_clients gauge
                sanrl_websocket_clients 1
                # HELP sanrl_episodes_total Episodes stored.
                # TYPE sanrl_episodes_total counter
                sanrl_episodes_total{agent="1",mode="train"} 200
components:
  securitySchemes:
    bearerAuth:
      type: http
      scheme: bearer
      description: |
        Only when the daemon has a token (`--token-file`): POST, PUT and DELETE need
        `Authorization: Bearer <token>`, else 401.
  parameters:
    AgentId:
      name: id
      in: path
      required: true
      description: The agent's id. An id that is not a positive integer matches no agent (404).
      schema:
        type: integer
        format: int64
        minimum: 1
    RunId:
      name: run
      in: path
      required: true
      description: The run's id; a run of another agent is 404.
      schema:
        type: integer
        format: int64
        minimum: 1
    NetworkName:
      name: name
      in: path
      required: true
      schema:
        $ref: '#/components/schemas/Name'
    MapName:
      name: name
      in: path
      required: true
      schema:
        $ref: '#/components/schemas/Name'
    EpisodeMode:
      name: mode
      in: query
      required: false
      description: Only episodes of this mode; both when absent.
      schema:
        $ref: '#/components/schemas/Mode'
    Offset:
      name: offset
      in: query
      required: false
      schema:
        type: integer
        minimum: 0
        maximum: 1099511627776
        default: 0
    Limit:
      name: limit
      in: query
      required: false
      schema:
        type: integer
        minimum: 1
        maximum: 1000
        default: 100
    StreamTypes:
      name: types
      in: query
      required: false
      description: |
        The frame types to send, comma-separated, from `tick`, `decision`, `episode`
        (`episode` and `episodes` frames), `priorities`, `run`, `link`. Every type by default.
      schema:
        type: string
        pattern: '^(tick|decision|episode|priorities|run|link)(,(tick|decision|episode|priorities|run|link))*$'
      examples:
        progress:
          summary: A progress bar and a learning curve, nothing live
          value: run,episode
    TickHz:
      name: tick_hz
      in: query
      required: false
      description: At most this many `tick` frames per wall-clock second (fractions from 0.01; 0 for none).
      schema:
        type: number
        minimum: 0
        maximum: 60
        default: 30
    DecisionHz:
      name: decision_hz
      in: query
      required: false
      description: |
        At most this many `decision` frames per wall-clock second, the latest winning
        (fractions from 0.01; 0 for none); or `all`, every decision while the client keeps up,
        each before the episode it led to.
      schema:
        oneOf:
          - type: number
            minimum: 0
            maximum: 60
          - type: string
            enum: [all]
        default: 10
      examples:
        dashboard:
          summary: The network view of a dashboard
          value: 10
        trace:
          summary: Every decision of a run, for a trace
          value: all
    EpisodeHz:
      name: episode_hz
      in: query
      required: false
      description: |
        0: every episode in its own `episode` frame. N: `episodes` batches, at most N a second
        (fractions from 0.01). A client too slow for its rate gets coarser batches.
      schema:
        type: number
        minimum: 0
        maximum: 60
        default: 10
      examples:
        curve:
          summary: A learning curve at pace max (the default)
          value: 10
        every:
          summary: Every episode, one frame each
          value: 0
  responses:
    BadRequest:
      description: Malformed JSON, a wrong type, an unknown field or a bad value; nothing changed.
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: bad_request
              message: must be in [0, 1]
              path: params.gamma
    Unauthorized:
      description: A token is configured and the request has no `Authorization` header or the wrong token.
      headers:
        WWW-Authenticate:
          schema:
            type: string
            example: Bearer
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: unauthorized
              message: missing or wrong bearer token
    Unavailable:
      description: |
        The database is unreachable for now (PostgreSQL restarting, the network down; the
        daemon reconnects by itself), or the daemon is shutting down. Try again later, or
        another replica. Every route that needs the database may answer this.
      headers:
        Retry-After:
          schema:
            type: integer
          description: Seconds to wait before trying again (while the database is away).
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: unavailable
              message: 'the database is unreachable: PostgreSQL at postgresql://db/sanrl is unreachable: ...'
    NotFound:
      description: The agent, network, map or run is unknown.
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: not_found
              message: no agent 42
    RunActive:
      description: The agent has an active (queued or running) run.
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: conflict
              message: agent 1 has an active run (4)
    PayloadTooLarge:
      description: The body is over 1 MiB.
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: payload_too_large
              message: body over 1048576 bytes
    UnsupportedMediaType:
      description: The body's Content-Type is not application/json.
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: unsupported_media_type
              message: Content-Type must be application/json
    InvalidDocument:
      description: The document is valid JSON but not a valid network or map; `path` names the offending value.
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: invalid_document
              message: unknown condition "Enemi"
              path: modules[1].pre[0]
    WorldMismatch:
      description: The network cannot run in that world (path `world`), or the world kind is not available (path `world.kind`).
      content:
        application/json:
          schema:
            $ref: '#/components/schemas/Error'
          example:
            error:
              code: invalid_document
              message: 'network "fly" cannot run in this world: no behaviour "Fly"'
              path: world
  schemas:
    Error:
      type: object
      additionalProperties: false
      required: [error]
      properties:
        error:
          type: object
          additionalProperties: false
          required: [code, message]
          properties:
            code:
              type: string
              enum: [invalid_json, bad_request, unauthorized, not_found, method_not_allowed, conflict, payload_too_large, unsupported_media_type, invalid_document, upgrade_required, header_too_large, internal, unavailable]
            message:
              type: string
            path:
              type: string
              description: JSON path of the offending value; always present for 422.
    Name:
      type: string
      minLength: 1
      maxLength: 128
      pattern: '^[A-Za-z0-9_.-]+$'
    Literal:
      type: string
      description: A condition name, or `!` and a condition name for its negation.
      pattern: '^!?[A-Za-z0-9_.-]{1,128}$'
    State:
      type: array
      description: A state, written as the list of its true conditions in the network's condition order (`[]` when all are false).
      items:
        $ref: '#/components/schemas/Name'
    Mode:
      type: string
      enum: [train, test]
    Learner:
      type: string
      description: |
        `san-rl-consistent` (recommended): trained once, it chooses by the reward the current
        priorities define. Per-goal values Q_g(s, x) estimate each goal's reward soundly (γ 1,
        one update per distinct pair per episode with a visit-aware step, reward-to-go, a
        state's choice held for the episode); the network decides, goal-directed, until the
        values of the modules in play are known, and known values overrule it where their gap
        under the current priorities exceeds `confidence` standard errors. `san-rl` (the
        paper's SAN-RL), `q-learning` (its baseline), or `san-rl-vector`: SAN-RL with one value
        per goal, Q_g(s, x), each learned from that goal's reward component, and the value
        activation ω Σ_g (p_g / Σp) Q_g(s, x) under the current priorities. Each learner's
        defaults are its recommended settings (the paper's for the paper's learners).
      enum: [san-rl-consistent, san-rl, q-learning, san-rl-vector]
    Outcome:
      type: string
      description: |
        How an episode ended: in the navigation world (sim, robot) reached, dead or timeout;
        in a symbolic world achieved (every goal's component at its best before the horizon)
        or horizon.
      enum: [reached, dead, timeout, achieved, horizon]
    Priorities:
      type: object
      description: Goal name to priority, each a number from 0 to 1000000.
      additionalProperties:
        type: number
        minimum: 0
        maximum: 1000000
    Components:
      type: object
      description: Goal name to that goal's reward component (in [-1, 0] in the sim world).
      additionalProperties:
        type: number
    Health:
      type: object
      additionalProperties: false
      required: [status, version, agents, active_runs, database]
      properties:
        status:
          type: string
          enum: [ok, stopping]
          description: |
            `stopping` once a shutdown has begun (runs are being interrupted; among replicas,
            handed back to the others).
        database:
          type: string
          enum: [ok, unreachable]
          description: Whether the daemon reaches its database now (a SQLite file always does).
        replica:
          type: string
          description: On a PostgreSQL database shared by replicas, this daemon's name (`--replica`).
        version:
          type: string
          description: The daemon's version (the project version).
        agents:
          type: integer
          minimum: 0
          description: How many agents the daemon hosts.
        active_runs:
          type: integer
          minimum: 0
          description: How many runs are queued or running.
    SpreadingParamsInput:
      type: object
      additionalProperties: false
      description: Maes' spreading parameters; each key optional, defaults in `SpreadingParams`.
      properties:
        pi:
          type: number
          exclusiveMinimum: true
          minimum: 0
        theta:
          type: number
          exclusiveMinimum: true
          minimum: 0
        phi:
          type: number
          minimum: 0
        zeta:
          type: number
          exclusiveMinimum: true
          minimum: 0
        delta:
          type: number
          minimum: 0
        omega:
          type: number
          minimum: 0
        theta_decay:
          type: number
          exclusiveMinimum: true
          minimum: 0
          exclusiveMaximum: true
          maximum: 1
        executability:
          type: number
          exclusiveMinimum: true
          minimum: 0
          maximum: 1
        truth_step:
          type: number
          exclusiveMinimum: true
          minimum: 0
          maximum: 1
        decision_period:
          type: number
          minimum: 0
          maximum: 1000000
    SpreadingParams:
      type: object
      required: [pi, theta, phi, zeta, delta, omega, theta_decay, executability, truth_step, decision_period]
      properties:
        pi:
          type: number
          default: 20
          description: mean activation π
        theta:
          type: number
          default: 45
          description: initial threshold θ
        phi:
          type: number
          default: 20
          description: activation per true literal φ
        zeta:
          type: number
          default: 70
          description: activation per goal ζ (Maes' γ)
        delta:
          type: number
          default: 50
          description: activation taken per protected goal δ
        omega:
          type: number
          default: 20
          description: weight ω of the learned value function
        theta_decay:
          type: number
          default: 0.9
          description: θ ← decay·θ when nothing can be selected
        executability:
          type: number
          default: 0.5
          description: a module is executable when the product of its preconditions' truths reaches this (docs/algorithm.md §6)
        truth_step:
          type: number
          default: 0.25
          description: with continuous conditions, a decision is due when a truth has moved this much since the last
        decision_period:
          type: number
          default: 2.0
          description: with continuous conditions, a decision is due this many s after the last (0 never)
    ConditionDocument:
      description: |
        A boolean condition by its name, or a continuous one (docs/algorithm.md §6): a sensor of
        the world's whose reading an activator turns into a truth in [0, 1]. Also rejected (422):
        a ramp whose `to` is not above its `from`, a field of another kind of activator, and, when
        an agent is created, a sensor its world does not provide.
      oneOf:
        - $ref: '#/components/schemas/Name'
        - type: object
          additionalProperties: false
          required: [name, sensor]
          properties:
            name:
              $ref: '#/components/schemas/Name'
            sensor:
              $ref: '#/components/schemas/Name'
            activator:
              type: object
              additionalProperties: false
              required: [kind]
              description: |
                `boolean` (the default): 1 when the reading is not 0, no other field;
                `threshold`: 1 at or above `at`, which it needs; `ramp`: 0 at or below `from`,
                1 at or above `to`, linear between, both needed and `to` above `from`. Any kind
                takes `inverse` (1 − that). A field of another kind is rejected (422).
              properties:
                kind:
                  type: string
                  enum: [boolean, threshold, ramp]
                at:
                  type: number
                from:
                  type: number
                to:
                  type: number
                inverse:
                  type: boolean
    ModuleDocument:
      type: object
      additionalProperties: false
      required: [name, pre, add]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        pre:
          type: array
          items:
            $ref: '#/components/schemas/Literal'
        add:
          type: array
          items:
            $ref: '#/components/schemas/Literal'
        del:
          type: array
          items:
            $ref: '#/components/schemas/Literal'
    GoalDocument:
      type: object
      additionalProperties: false
      required: [name, literal]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        literal:
          $ref: '#/components/schemas/Literal'
        priority:
          type: number
          minimum: 0
          default: 1.0
    NetworkDocument:
      type: object
      additionalProperties: false
      description: |
        A network as users write it (docs/algorithm.md §1). Also rejected (422): an unknown
        condition in a literal, duplicate condition, module or goal names, a literal beside its
        negation in one list, a literal in both `add` and `del`, two goals on one literal.
      required: [name, conditions, modules, goals]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        conditions:
          type: array
          minItems: 1
          items:
            $ref: '#/components/schemas/ConditionDocument'
        modules:
          type: array
          minItems: 1
          items:
            $ref: '#/components/schemas/ModuleDocument'
        goals:
          type: array
          items:
            $ref: '#/components/schemas/GoalDocument'
        params:
          $ref: '#/components/schemas/SpreadingParamsInput'
    Module:
      type: object
      required: [name, pre, add, del]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        pre:
          type: array
          items:
            $ref: '#/components/schemas/Literal'
        add:
          type: array
          items:
            $ref: '#/components/schemas/Literal'
        del:
          type: array
          items:
            $ref: '#/components/schemas/Literal'
    Goal:
      type: object
      required: [name, literal, priority]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        literal:
          $ref: '#/components/schemas/Literal'
        priority:
          type: number
          minimum: 0
    Network:
      type: object
      description: A completed network document (every optional part filled in).
      required: [name, conditions, modules, goals, params]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        conditions:
          type: array
          items:
            $ref: '#/components/schemas/ConditionDocument'
        modules:
          type: array
          items:
            $ref: '#/components/schemas/Module'
        goals:
          type: array
          items:
            $ref: '#/components/schemas/Goal'
        params:
          $ref: '#/components/schemas/SpreadingParams'
    NetworkEntry:
      type: object
      required: [name, builtin, network]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        builtin:
          type: boolean
          description: True for the built-in `navigation`.
        network:
          $ref: '#/components/schemas/Network'
    NetworkValid:
      type: object
      required: [valid, network]
      additionalProperties: false
      properties:
        valid:
          type: boolean
          enum: [true]
        network:
          $ref: '#/components/schemas/Network'
    SpreadRequest:
      type: object
      required: [network]
      additionalProperties: false
      properties:
        network:
          description: A stored network's name, or a network document.
          oneOf:
            - $ref: '#/components/schemas/Name'
            - $ref: '#/components/schemas/NetworkDocument'
        state:
          type: array
          description: Literals, one each (`C`, `!C`, or `C=0.7` for a truth); unlisted conditions are false.
          items:
            type: string
        priorities:
          type: object
          description: Goal priorities by name over the network's defaults.
          additionalProperties:
            type: number
        cycles:
          type: integer
          minimum: 1
          maximum: 10000
          default: 10
        seed:
          type: integer
          minimum: 0
          default: 0
    SpreadTrace:
      type: object
      required: [cycles]
      additionalProperties: false
      properties:
        cycles:
          type: array
          items:
            type: object
            required: [activation, theta, selected]
            properties:
              activation:
                type: object
                additionalProperties:
                  type: number
              theta:
                type: number
              selected:
                type: string
                nullable: true
    NetworkPolicyRequest:
      type: object
      required: [network]
      additionalProperties: false
      properties:
        network:
          description: A stored network's name, or a network document.
          oneOf:
            - $ref: '#/components/schemas/Name'
            - $ref: '#/components/schemas/NetworkDocument'
        priorities:
          type: object
          additionalProperties:
            type: number
        seed:
          type: integer
          minimum: 0
          default: 0
    NetworkPolicy:
      type: object
      required: [network, priorities, conditions, complete, cycle_bound, policy]
      additionalProperties: false
      properties:
        network:
          type: string
        priorities:
          type: object
          additionalProperties:
            type: number
        conditions:
          type: array
          items:
            type: string
        complete:
          type: boolean
          description: The list holds all 2^n states (false past ten conditions, or when the time budget ended it).
        cycle_bound:
          type: integer
        policy:
          type: array
          items:
            type: object
            required: [state, selected, cycles, executable]
            properties:
              state:
                type: array
                items:
                  type: string
              selected:
                type: string
                nullable: true
              cycles:
                type: integer
              executable:
                type: array
                items:
                  type: string
    NetworkList:
      type: object
      required: [items]
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/NetworkEntry'
    Point:
      type: object
      additionalProperties: false
      required: [x, y]
      properties:
        x:
          type: number
          description: m
        y:
          type: number
          description: m
    EnemyDocument:
      type: object
      additionalProperties: false
      required: [position]
      properties:
        position:
          $ref: '#/components/schemas/Point'
        fire_range:
          type: number
          exclusiveMinimum: true
          minimum: 0
          default: 6.0
          description: m; shoots while the robot is within it
        fire_interval:
          type: number
          exclusiveMinimum: true
          minimum: 0
          default: 2.0
          description: s between shots, the first the moment the robot enters range
        hit_k:
          type: number
          minimum: 0
          default: 1.0
          description: m; a shot hits with probability min(hit_p_max, hit_k / distance)
        hit_p_max:
          type: number
          minimum: 0
          maximum: 1
          default: 0.2
    RobotParamsDocument:
      type: object
      additionalProperties: false
      properties:
        speed:
          type: number
          exclusiveMinimum: true
          minimum: 0
          default: 2.5
          description: m/s at speed factor 1
        max_turn_rate:
          type: number
          exclusiveMinimum: true
          minimum: 0
          default: 180
          description: deg/s
        sensor_range:
          type: number
          minimum: 0
          default: 6.5
          description: m; enemies are seen (condition Enemy) within it
        hit_damage:
          type: number
          minimum: 0
          default: 0.6
          description: health lost per hit; health below 0 is death
        hit_slowdown:
          type: number
          exclusiveMinimum: true
          minimum: 0
          maximum: 1
          default: 0.8
          description: speed factor multiplied per hit
        hide_beta:
          type: number
          minimum: 0
          maximum: 90
          default: 24
          description: deg; Hide's tangent to the fire circle turned outward by β
    MapDocument:
      type: object
      additionalProperties: false
      description: A map as users write it (docs/navigation-world.md, `sim/map.hpp`); numbers must be finite.
      required: [name, start, target]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        start:
          $ref: '#/components/schemas/Point'
        heading:
          type: number
          default: 0
          description: deg at the start, 0 = east, counter-clockwise
        target:
          $ref: '#/components/schemas/Point'
        target_radius:
          type: number
          exclusiveMinimum: true
          minimum: 0
          default: 0.5
          description: m; AtTarget within it
        enemies:
          type: array
          default: []
          items:
            $ref: '#/components/schemas/EnemyDocument'
        robot:
          $ref: '#/components/schemas/RobotParamsDocument'
        tick:
          type: number
          exclusiveMinimum: true
          minimum: 0
          default: 0.05
          description: s of simulated time per control tick; at most time_limit
        time_limit:
          type: number
          exclusiveMinimum: true
          minimum: 0
          default: 60
          description: s; a timeout counts as not reaching the target
        idle_time:
          type: number
          minimum: 0
          default: 1.0
          description: s a non-executable behaviour idles before it halts
    Enemy:
      type: object
      required: [position, fire_range, fire_interval, hit_k, hit_p_max]
      properties:
        position:
          $ref: '#/components/schemas/Point'
        fire_range:
          type: number
        fire_interval:
          type: number
        hit_k:
          type: number
        hit_p_max:
          type: number
    RobotParams:
      type: object
      required: [speed, max_turn_rate, sensor_range, hit_damage, hit_slowdown, hide_beta]
      properties:
        speed:
          type: number
        max_turn_rate:
          type: number
        sensor_range:
          type: number
        hit_damage:
          type: number
        hit_slowdown:
          type: number
        hide_beta:
          type: number
    Map:
      type: object
      description: A completed map document (every default filled in).
      required: [name, start, heading, target, target_radius, enemies, robot, tick, time_limit, idle_time]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        start:
          $ref: '#/components/schemas/Point'
        heading:
          type: number
        target:
          $ref: '#/components/schemas/Point'
        target_radius:
          type: number
        enemies:
          type: array
          items:
            $ref: '#/components/schemas/Enemy'
        robot:
          $ref: '#/components/schemas/RobotParams'
        tick:
          type: number
        time_limit:
          type: number
        idle_time:
          type: number
    MapEntry:
      type: object
      required: [name, builtin, map]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        builtin:
          type: boolean
          description: True for the built-in `paper`, `fig6`, `ambush` and `lookout`.
        map:
          $ref: '#/components/schemas/Map'
    MapList:
      type: object
      required: [items]
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/MapEntry'
    World:
      description: Where the agent acts.
      oneOf:
        - $ref: '#/components/schemas/SimWorld'
        - $ref: '#/components/schemas/RobotWorld'
        - $ref: '#/components/schemas/SymbolicWorld'
      discriminator:
        propertyName: kind
        mapping:
          sim: '#/components/schemas/SimWorld'
          robot: '#/components/schemas/RobotWorld'
          symbolic: '#/components/schemas/SymbolicWorld'
    SymbolicWorld:
      type: object
      additionalProperties: false
      description: |
        A symbolic world over the agent's network: each module runs for its `duration` and
        then its effects (by default its add and delete lists) happen with probability
        `success`; a module that is not executable idles `idle_time` s; exogenous `events`
        make a literal true at a `rate` per second while it is false; each goal's reward
        component is the time to achieve it (`-t / horizon`, -1 if never) or, for kind
        `count`, the achievements within the horizon over a `target`. Either a built-in
        (`{"kind": "symbolic", "domain": "office"}` or `"jobs"`, stored as given) or the whole document
        inline (validated against the network, errors naming the field such as
        `world.modules[2].success` with status 422; stored with every setting filled in).
        Modules it does not list take 1 s and always succeed; goals it gives no reward take
        the time to achieve them.
      required: [kind]
      properties:
        kind:
          type: string
          enum: [symbolic]
        domain:
          type: string
          description: A built-in symbolic world (`office`, over the built-in network `office`); alone with `kind`.
          example: office
        name:
          $ref: '#/components/schemas/Name'
        tick:
          type: number
          exclusiveMinimum: 0
          default: 0.5
          description: s of simulated time per control tick
        horizon:
          type: number
          exclusiveMinimum: 0
          description: s; required for an inline document
        idle_time:
          type: number
          minimum: 0
          default: 1
        initial:
          type: array
          description: The conditions true at the start of an episode (literals; the rest false).
          items:
            type: string
        quantities:
          type: array
          description: |
            Numbers the world keeps beside its conditions, each a sensor of the world that a
            continuous condition reads through its activator; a sensed condition's discretised
            truth is what the world's preconditions, events and goals see, and no literal of
            one may be set in `initial`, `effects` or `events`. Written out only when there are any.
          items:
            $ref: '#/components/schemas/SymbolicQuantity'
        modules:
          type: array
          items:
            $ref: '#/components/schemas/SymbolicModule'
        events:
          type: array
          items:
            $ref: '#/components/schemas/SymbolicEvent'
        rewards:
          type: array
          items:
            $ref: '#/components/schemas/SymbolicReward'
        until:
          type: string
          enum: [achieved, horizon]
          default: achieved
          description: The episode ends at the horizon, or (achieved) once no goal's component can gain more.
    SymbolicModule:
      type: object
      additionalProperties: false
      required: [name]
      properties:
        name:
          type: string
          description: A module of the network.
        duration:
          type: number
          exclusiveMinimum: 0
          default: 1
        success:
          type: number
          minimum: 0
          maximum: 1
          default: 1
        effects:
          type: array
          description: Literals made true on success, in place of the module's add and delete lists.
          items:
            type: string
        changes:
          type: object
          description: Quantity name to the amount added on success (within its bounds).
          additionalProperties:
            type: number
          example: {battery: 0.6}
    SymbolicQuantity:
      type: object
      additionalProperties: false
      required: [name]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        initial:
          type: number
          default: 0
          description: Its value at the start of each episode, within min and max.
        min:
          type: number
          description: The lowest it goes; none when left out.
        max:
          type: number
          description: The highest it goes, not below min; none when left out.
        rate:
          type: number
          default: 0
          description: Its drift per second, applied every tick.
    SymbolicEvent:
      type: object
      additionalProperties: false
      required: [name, literal, rate]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        literal:
          type: string
          example: MailWaiting
        rate:
          type: number
          minimum: 0
          description: per second, while the literal does not hold
    SymbolicReward:
      type: object
      additionalProperties: false
      required: [goal, kind]
      properties:
        goal:
          type: string
          description: A goal of the network.
        kind:
          type: string
          enum: [time, count]
        target:
          type: number
          exclusiveMinimum: 0
          description: count only; default 1
    SimWorld:
      type: object
      additionalProperties: false
      description: The built-in navigation simulator on a stored map.
      required: [kind, map]
      properties:
        kind:
          type: string
          enum: [sim]
        map:
          $ref: '#/components/schemas/Name'
    RobotSensor:
      type: object
      additionalProperties: false
      required: [name, topic, type]
      properties:
        name:
          $ref: '#/components/schemas/Name'
        topic:
          type: string
          description: A ROS name; not the command topic, and of one type wherever it is read.
          example: /battery
        type:
          type: string
          example: sensor_msgs/BatteryState
        field:
          type: string
          default: data
          description: The path to the reading, as `ros2 topic echo --field` names it (a number indexes an array); a number, or a boolean read as 1 or 0.
          example: percentage
        max_age:
          type: number
          minimum: 0.01
          maximum: 600
          default: 1
          description: s
    RobotWorld:
      type: object
      additionalProperties: false
      description: |
        A physical robot through its rosbridge v2 server (ROS 1 or ROS 2). The bridge
        subscribes to the robot's odometry (`nav_msgs/Odometry`), enemy detections
        (`geometry_msgs/PoseArray`, positions in the odometry frame) and health
        (`std_msgs/Float32`), and publishes `geometry_msgs/Twist` commands at most
        `control_rate` times a second, one per odometry message. The task (target, its
        radius, the robot's speed, turn rate, sensor range and Hide's β, the time limit) is the
        map's, in the odometry frame; the map's enemies only lend their fire range to Hide.
        Each episode starts with the `reset_service` (args `{"seed": N}`, or `{}` when
        `reset_seed` is false) and the first odometry after it. The robot gets a zero Twist
        at the end of every episode and run, on a cancel, when the link closes (world
        changed, agent deleted, daemon stopped) and whenever odometry is older than
        `odom_timeout`, which also pauses the episode's clock. A lost link is retried with
        backoff from `reconnect_min` doubling to `reconnect_max`. Stamps of ROS 1
        (`secs`/`nsecs`) and ROS 2 (`sec`/`nanosec`) are both read; odometry whose stamp does
        not move forward is refused. Shown with every setting filled in.

        With `domain`, `conditions` or `modules` the robot runs any network instead of the
        navigation task: each of the network's conditions is a field of a topic with a
        `predicate`, each module a ROS 2 action (rosbridge 2.x's `send_action_goal`,
        `cancel_action_goal`, `action_feedback`, `action_result`) whose goal is sent as written,
        and each goal's reward is the time to achieve it or a count over the `horizon`, as in a
        symbolic world. `domain` (a built-in symbolic world: `office`, `jobs`) binds everything
        not listed by the names `sanrl-simbot --domain` serves (condition `C` on
        `/sanrl/conditions/C` as `std_msgs/Bool`, module `M` the action `/sanrl/modules/M` of
        type `sanrl_msgs/action/RunModule`, a sensed condition's sensor `S` on
        `/sanrl/quantities/S`), takes that world's tick, horizon, `until` and rewards, and reads
        the robot's time from `/clock`. Without a domain, a condition or module the bindings do
        not cover is a 422 naming it. A signal older than its `max_age` pauses the episode and
        cancels the running goal, decided again once every signal is fresh; the running goal is
        also cancelled at the end of each episode and run, on a cancel, when the link closes and
        on SIGTERM. The map, topics, control_rate and odom_timeout belong to the navigation task
        and are not shown for such a world.
      required: [kind, url]
      properties:
        kind:
          type: string
          enum: [robot]
        url:
          type: string
          description: The rosbridge server, `ws://host[:port][/path]` (no TLS; put a proxy in front for `wss`).
          example: ws://192.0.2.10:9090
        domain:
          type: string
          description: A built-in symbolic world whose naming, task and rewards fill what is not listed.
          example: office
        conditions:
          type: array
          description: The network's boolean conditions, in its order once shown.
          items:
            $ref: '#/components/schemas/RobotCondition'
        modules:
          type: array
          description: The network's modules, in its order once shown.
          items:
            $ref: '#/components/schemas/RobotModule'
        rewards:
          type: array
          description: A reward per goal of the network (time by default), as a symbolic world's.
          items:
            $ref: '#/components/schemas/SymbolicReward'
        tick:
          type: number
          minimum: 0.001
          maximum: 3600
          description: s of the robot's time between looks at the signals (0.5, or the domain's)
        horizon:
          type: number
          minimum: 0.001
          maximum: 10000000
          description: s of the robot's time an episode lasts at most (60, or the domain's)
        until:
          type: string
          enum: [achieved, horizon]
          description: end the episode when every goal is achieved, or only at the horizon
        clock:
          type: string
          description: a `rosgraph_msgs/Clock` topic that is the robot's time, in ROS 2's spelling (sec, nanosec) or ROS 1's (secs, nsecs) (`/clock` with a domain); empty for the wall clock
        clock_max_age:
          type: number
          minimum: 0.01
          maximum: 600
          default: 1
          description: s; an older clock pauses the episode as a stale signal does
        map:
          $ref: '#/components/schemas/Name'
        topics:
          $ref: '#/components/schemas/RobotTopics'
        sensors:
          type: array
          description: |
            Sensors of the robot's own, each a field of a topic's messages, after the navigation
            task's five (enemy_distance, in_fire_range, health, target_distance, time_left): a
            continuous condition reads one through its activator, and a Bool field read through
            the boolean activator is a boolean condition. A sensor without a reading younger than
            its `max_age` pauses the episode with the robot stopped, as stale odometry does, and
            the episode starts once each has a reading. Written out only when there are any.
          items:
            $ref: '#/components/schemas/RobotSensor'
        control_rate:
          type: number
          minimum: 1
          maximum: 200
          default: 20
          description: Hz, at most one command per odometry message
        throttle_rate:
          type: integer
          minimum: 0
          maximum: 60000
          default: 0
          description: ms, the rosbridge `subscribe` option for each subscription
        queue_length:
          type: integer
          minimum: 0
          maximum: 1000
          default: 1
          description: the rosbridge `subscribe` option for each subscription
        odom_timeout:
          type: number
          minimum: 0.01
          maximum: 60
          default: 0.5
          description: s; older odometry stops the robot (zero Twist) and pauses the episode
        cmd_vel:
          type: string
          description: A robot world binding a network, a geometry_msgs/Twist topic that gets the zero Twist at every stop.
          example: /cmd_vel
        reset_service:
          type: string
          default: /sanrl/reset
          description: called at each episode's start; empty for none
        reset_seed:
          type: boolean
          default: true
          description: 'pass the episode''s seed to the reset service as `{"seed": N}`'
        reset_timeout:
          type: number
          minimum: 0.1
          maximum: 600
          default: 5
          description: s to wait for the reset's response and the first odometry after it
        reconnect_min:
          type: number
          minimum: 0.05
          maximum: 60
          default: 0.1
        reconnect_max:
          type: number
          minimum: 0.05
          maximum: 600
          default: 5
    RobotCondition:
      type: object
      additionalProperties: false
      description: A condition of the network from a field of a topic.
      required: [name]
      properties:
        name:
          type: string
        topic:
          type: string
          example: /docked
        type:
          type: string
          example: std_msgs/Bool
        field:
          type: string
          default: data
          description: the field path, as `ros2 topic echo --field` names it; a boolean reads as 1 or 0
        predicate:
          type: object
          additionalProperties: false
          minProperties: 1
          maxProperties: 1
          description: 'when the reading makes the condition true: `{"equals": true}` (the default), `{"above": x}` or `{"below": x}`'
          properties:
            equals:
              oneOf:
                - type: number
                - type: boolean
            above:
              type: number
            below:
              type: number
        max_age:
          type: number
          minimum: 0.01
          maximum: 600
          default: 1
          description: s; an older reading (or none) pauses the episode with the robot safe
    RobotModule:
      type: object
      additionalProperties: false
      description: 'A competence module of the network as one of the robot''s skills, by `kind`: a ROS 2 action (`action`, `action_type`, `goal`; rosbridge 2.x''s action ops), a ROS 1 actionlib action over its topics (`action` is the server''s namespace, `<action>/goal`, `/cancel`, `/status`, `/feedback`, `/result`; `action_type` such as move_base_msgs/MoveBaseAction), a service call (`service`, `request`; it ends with its response, succeeded unless the response says `"success": false`; a service call cannot be cancelled, so a stop only stops waiting for it), or a topic publish (`topic`, `type`, `message`) that runs until the literal `until` holds, fails after `timeout` s of the robot''s time (0, the default: never), is published again at every tick with `repeat`, and publishes `stop` whenever it ends or is stopped. A key of another kind is a 400 naming it.'
      required: [name]
      properties:
        name:
          type: string
        kind:
          type: string
          enum: [action, actionlib, service, topic]
          default: action
        action:
          type: string
          example: /navigate_to_pose
        action_type:
          type: string
          example: nav2_msgs/action/NavigateToPose
        goal:
          type: object
          description: the goal message, sent as written at each start of the module
        service:
          type: string
          example: /dock
        request:
          type: object
          description: the service's request, sent as written
        topic:
          type: string
          example: /cmd_vel
        type:
          type: string
          example: geometry_msgs/Twist
        message:
          type: object
          description: the message published when the module starts
        until:
          type: string
          description: the network's literal whose holding completes a topic module
          example: AtDesk
        timeout:
          type: number
          minimum: 0
        repeat:
          type: boolean
          default: false
        stop:
          type: object
          description: published whenever a topic module ends or is stopped (a zero Twist, say)
    RobotTopics:
      type: object
      additionalProperties: false
      description: Topic names and message types on the robot, by role; each optional.
      properties:
        odom:
          $ref: '#/components/schemas/RobotTopic'
        enemies:
          $ref: '#/components/schemas/RobotTopic'
        health:
          $ref: '#/components/schemas/RobotTopic'
        cmd_vel:
          $ref: '#/components/schemas/RobotTopic'
    RobotTopic:
      type: object
      additionalProperties: false
      description: 'Defaults: odom `/odom` `nav_msgs/Odometry`, enemies `/sanrl/enemies` `geometry_msgs/PoseArray`, health `/sanrl/health` `std_msgs/Float32`, cmd_vel `/cmd_vel` `geometry_msgs/Twist`. ROS 2 type names (`nav_msgs/msg/Odometry`) are fine.'
      properties:
        topic:
          type: string
          example: /odom
        type:
          type: string
          example: nav_msgs/Odometry
    RobotLink:
      type: object
      description: The state of an agent's link to its robot.
      required: [url, state, error, connects, since]
      properties:
        url:
          type: string
        state:
          type: string
          enum: [connecting, connected, disconnected, closed]
        error:
          type: string
          description: why the last connection ended or failed (empty when none did)
        connects:
          type: integer
          minimum: 0
          description: successful connections so far
        since:
          type: number
          description: Seconds since the Unix epoch of the last change (0 before the first).
    LearnerParamsInput:
      type: object
      additionalProperties: false
      description: |
        Overrides of the learner's defaults and of the network's spreading parameters (ranges
        as in `SpreadingParamsInput`); each key optional. A parameter of another learner is
        refused (400, path `params.<name>`): trust, margin, confidence and hold_goals are
        san-rl-consistent's; first_visit, centre, fallback, hold_choice and
        balanced_exploration the SAN-RL learners'; values san-rl's and san-rl-vector's; executable_max Q-learning's. The paper's learners default to γ 0.9,
        α 0.1, ε 0.1 and every flag off; san-rl-consistent to γ 1, α_min 0.05, ε 0.2, trust 3,
        confidence 2 and first_visit, centre, fallback, reward_to_go, hold_choice and
        balanced_exploration on.
      properties:
        gamma:
          type: number
          minimum: 0
          maximum: 1
        alpha:
          type: number
          minimum: 0
          maximum: 1
        epsilon:
          type: number
          minimum: 0
          maximum: 1
        alpha_min:
          type: number
          minimum: 0
          maximum: 1
          description: '> 0: the visit-aware step max(1/n, alpha_min) at a pair''s n-th update instead of alpha'
        trust:
          type: number
          minimum: 0
          maximum: 1000000
          description: san-rl-consistent, updates before a value may overrule the network
        margin:
          type: number
          minimum: 0
          maximum: 1
          description: san-rl-consistent, the reward gap a value must exceed besides its uncertainty
        confidence:
          type: number
          minimum: 0
          maximum: 10
          description: san-rl-consistent, standard errors of the gap needed to overrule (0 none)
        first_visit:
          type: boolean
          description: one update per distinct (state, module) pair per episode
        centre:
          type: boolean
          description: the value term centred over the executable modules tried
        fallback:
          type: boolean
          description: when none reaches θ within the cycle bound, the most active executable module
        executable_max:
          type: boolean
          description: Q-learning, the bootstrap maximum over executable modules only
        hold_goals:
          type: boolean
          description: san-rl-consistent, the goal term spread at the network's own priorities
        reward_to_go:
          type: boolean
          description: a decision's return is the reward after it, not the whole episode's
        hold_choice:
          type: boolean
          description: a state's first choice in an episode holds at its later decisions
        balanced_exploration:
          type: boolean
          description: an exploration takes the executable module tried least in the state
        values:
          type: string
          enum: [table, linear]
          description: |
            san-rl and san-rl-vector: the values as a table over the discretised state (the
            default, the paper's), or linear over the truths' features, a bias, each truth and
            each pair's product, one weight vector per module (and goal); docs/algorithm.md §6.
        pi:
          type: number
          exclusiveMinimum: true
          minimum: 0
        theta:
          type: number
          exclusiveMinimum: true
          minimum: 0
        phi:
          type: number
          minimum: 0
        zeta:
          type: number
          exclusiveMinimum: true
          minimum: 0
        delta:
          type: number
          minimum: 0
        omega:
          type: number
          minimum: 0
        theta_decay:
          type: number
          exclusiveMinimum: true
          minimum: 0
          exclusiveMaximum: true
          maximum: 1
        executability:
          type: number
          exclusiveMinimum: true
          minimum: 0
          maximum: 1
        truth_step:
          type: number
          exclusiveMinimum: true
          minimum: 0
          maximum: 1
        decision_period:
          type: number
          minimum: 0
          maximum: 1000000
    AgentParams:
      type: object
      description: Every effective parameter, the learner's (those of `LearnerParamsInput` that apply to it; the Q-learning baseline has gamma, alpha, epsilon, alpha_min, executable_max and reward_to_go) then the network's.
      required: [gamma, alpha, epsilon, pi, theta, phi, zeta, delta, omega, theta_decay, executability, truth_step, decision_period]
      properties:
        gamma:
          type: number
          default: 0.9
          description: discount γ
        alpha:
          type: number
          default: 0.1
          description: learning rate α
        epsilon:
          type: number
          default: 0.1
          description: exploration ε (training runs only)
        pi:
          type: number
        theta:
          type: number
        phi:
          type: number
        zeta:
          type: number
        delta:
          type: number
        omega:
          type: number
        theta_decay:
          type: number
        executability:
          type: number
        truth_step:
          type: number
        decision_period:
          type: number
    CreateAgentRequest:
      type: object
      additionalProperties: false
      required: [network, learner, world]
      properties:
        name:
          type: string
          minLength: 1
          maxLength: 128
          description: Any label (need not be unique); the network's name when absent.
        network:
          $ref: '#/components/schemas/Name'
        learner:
          $ref: '#/components/schemas/Learner'
        world:
          $ref: '#/components/schemas/World'
        params:
          $ref: '#/components/schemas/LearnerParamsInput'
        seed:
          type: integer
          format: int64
          minimum: 0
          maximum: 9223372036854775807
          description: Seeds every random draw of the agent; drawn by the daemon when absent.
        priorities:
          $ref: '#/components/schemas/Priorities'
    Agent:
      type: object
      required: [id, name, network, learner, world, params, seed, priorities, episodes, run, link, created_at]
      properties:
        id:
          type: integer
          format: int64
          minimum: 1
          description: Never reused, not even after the agent is deleted and the daemon restarted.
        name:
          type: string
          minLength: 1
          maxLength: 128
        network:
          $ref: '#/components/schemas/Name'
        learner:
          $ref: '#/components/schemas/Learner'
        world:
          $ref: '#/components/schemas/World'
        params:
          $ref: '#/components/schemas/AgentParams'
        seed:
          type: integer
          format: int64
          minimum: 0
        priorities:
          $ref: '#/components/schemas/Priorities'
        episodes:
          type: integer
          minimum: 0
          description: Episodes stored, train and test; also the index the next episode gets.
        run:
          description: The agent's active (queued or running) run; null when it has none (GET the run by id for finished ones).
          type: object
          nullable: true
          allOf:
            - $ref: '#/components/schemas/Run'
        link:
          description: The robot link of a robot world; null for the simulator.
          type: object
          nullable: true
          allOf:
            - $ref: '#/components/schemas/RobotLink'
        created_at:
          type: string
          format: date-time
    AgentList:
      type: object
      required: [total, offset, limit, items]
      properties:
        total:
          type: integer
          minimum: 0
        offset:
          type: integer
          minimum: 0
          description: The offset asked for.
        limit:
          type: integer
          minimum: 1
          maximum: 1000
          description: The limit asked for (or the default).
        items:
          type: array
          items:
            $ref: '#/components/schemas/Agent'
    RunRequest:
      type: object
      additionalProperties: false
      required: [mode, episodes]
      properties:
        mode:
          $ref: '#/components/schemas/Mode'
        episodes:
          type: integer
          minimum: 1
          maximum: 100000
        pace:
          $ref: '#/components/schemas/Pace'
    Pace:
      type: string
      enum: [max, realtime]
      default: max
    RunStatus:
      type: string
      description: |
        `queued` and `running` are active. `interrupted`: the daemon stopped (or crashed)
        while the run was active; found at the next start-up. On a PostgreSQL database shared
        by replicas (docs/cluster.md) a run is not interrupted: a replica that stops hands it
        back (`queued`, its `completed` kept) and one that dies lets its lease end; another
        replica then claims it and resumes it from its last committed episode. `failed`: the
        run stopped on an error, given in `error`.
      enum: [queued, running, completed, cancelled, interrupted, failed]
    Run:
      type: object
      required: [id, agent_id, mode, pace, episodes, completed, status, error, created_at, finished_at]
      properties:
        id:
          type: integer
          format: int64
          minimum: 1
        agent_id:
          type: integer
          format: int64
          minimum: 1
        mode:
          $ref: '#/components/schemas/Mode'
        pace:
          $ref: '#/components/schemas/Pace'
        episodes:
          type: integer
          minimum: 1
          maximum: 100000
          description: Episodes requested.
        completed:
          type: integer
          minimum: 0
          description: Episodes of this run stored so far.
        status:
          $ref: '#/components/schemas/RunStatus'
        error:
          type: string
          description: Why the run failed; empty unless `status` is `failed`.
        created_at:
          type: string
          format: date-time
        finished_at:
          type: string
          pattern: '^$|^\d{4}-\d{2}-\d{2}T\d{2}:\d{2}:\d{2}(\.\d+)?Z$'
          description: When the run ended (RFC 3339); the empty string while it is active.
    Episode:
      type: object
      required: [index, run_id, mode, reward, components, outcome, duration, priorities, decisions, wasted_decisions, ticks]
      properties:
        index:
          type: integer
          minimum: 0
          description: The agent's episode number, from 0, over train and test episodes together.
        run_id:
          type: integer
          format: int64
          nullable: true
          description: The run it belonged to; null once that run is gone.
        mode:
          $ref: '#/components/schemas/Mode'
        reward:
          type: number
          description: The scalar reward, the components combined with `priorities`.
        components:
          $ref: '#/components/schemas/Components'
        outcome:
          $ref: '#/components/schemas/Outcome'
        duration:
          type: number
          minimum: 0
          description: s of simulated time
        priorities:
          $ref: '#/components/schemas/Priorities'
        decisions:
          type: integer
          minimum: 0
        wasted_decisions:
          type: integer
          minimum: 0
          description: Decisions of a non-executable module (the Q-learning baseline only; 0 for SAN-RL).
        ticks:
          type: integer
          minimum: 0
    EpisodeList:
      type: object
      required: [total, offset, limit, items]
      properties:
        total:
          type: integer
          minimum: 0
        offset:
          type: integer
          minimum: 0
          description: The offset asked for.
        limit:
          type: integer
          minimum: 1
          maximum: 1000
          description: The limit asked for (or the default).
        items:
          type: array
          items:
            $ref: '#/components/schemas/Episode'
    RunList:
      type: object
      required: [total, offset, limit, items]
      properties:
        total:
          type: integer
          minimum: 0
        offset:
          type: integer
          minimum: 0
          description: The offset asked for.
        limit:
          type: integer
          minimum: 1
          maximum: 1000
          description: The limit asked for (or the default).
        items:
          type: array
          items:
            $ref: '#/components/schemas/Run'
    QEntry:
      type: object
      additionalProperties: false
      required: [state, module, value, visits]
      properties:
        state:
          $ref: '#/components/schemas/State'
        module:
          $ref: '#/components/schemas/Name'
        value:
          type: number
          description: Q(s, x); for per-goal values, Σ_g (p_g / Σp) Q_g(s, x) under the current priorities.
        visits:
          type: number
          description: How many updates the pair has had (the visit-aware step and san-rl-consistent's trust use it).
        values:
          type: object
          description: Per-goal values Q_g(s, x) by goal name (san-rl-vector and san-rl-consistent; a goal not yet learned is 0).
          additionalProperties:
            type: number
    QTable:
      type: object
      additionalProperties: false
      required: [learner, modules, entries]
      example:
        learner: san-rl-vector
        modules: [GoToTarget, Hide]
        goals: [reach_target, stay_safe]
        priorities:
          reach_target: 1.1
          stay_safe: 1.0
        entries:
          - state: [Enemy]
            module: Hide
            value: -0.1476
            visits: 31
            values:
              reach_target: -0.25
              stay_safe: -0.035
      properties:
        learner:
          $ref: '#/components/schemas/Learner'
        modules:
          type: array
          description: The network's modules in network order.
          items:
            $ref: '#/components/schemas/Name'
        goals:
          type: array
          description: The network's goals in network order (san-rl-vector only).
          items:
            $ref: '#/components/schemas/Name'
        priorities:
          description: The priorities `value` is combined under (san-rl-vector only).
          allOf:
            - $ref: '#/components/schemas/Priorities'
        values:
          type: string
          enum: [linear]
          description: Present for an agent with `values` linear, whose entries are its weights' values at each tried pair's state.
        weights:
          $ref: '#/components/schemas/LinearWeights'
        entries:
          type: array
          items:
            $ref: '#/components/schemas/QEntry'
    LinearWeights:
      type: object
      additionalProperties: false
      required: [features, modules]
      description: A linear value's weights, Q(τ, x) = w_x · φ(τ).
      properties:
        features:
          type: array
          description: The features in order, "@bias", each condition, then "A*B" for each pair.
          items:
            type: string
        modules:
          type: object
          description: Per module its weight vector (one number per feature); for san-rl-vector an object of one vector per goal.
          additionalProperties:
            oneOf:
              - type: array
                items:
                  type: number
              - type: object
                additionalProperties:
                  type: array
                  items:
                    type: number
    PolicySample:
      type: object
      additionalProperties: false
      required: [readings, truths, values, module]
      properties:
        readings:
          type: object
          description: The sensors' readings at this point, for the ramp-sensed conditions (not a sensor two ramps read, whose truths the grid varies apart).
          additionalProperties:
            type: number
        truths:
          type: object
          description: Every condition's truth at this point.
          additionalProperties:
            type: number
        values:
          type: object
          description: Each module's value there, combined under the current priorities.
          additionalProperties:
            type: number
        module:
          type: string
          nullable: true
          description: The greedy choice from rest at these truths.
    PolicyEntry:
      type: object
      required: [state, module]
      properties:
        state:
          $ref: '#/components/schemas/State'
        module:
          type: string
          nullable: true
    Policy:
      type: object
      additionalProperties: false
      required: [priorities, policy]
      properties:
        priorities:
          $ref: '#/components/schemas/Priorities'
        policy:
          type: array
          items:
            $ref: '#/components/schemas/PolicyEntry'
        samples:
          type: array
          description: |
            A continuous network's or a linear agent's: the values and the choice over a grid of
            readings, each ramp at 5 readings from its from to its to (3 when that passes 1,024
            points), every other condition false and true; the first 1,024 points.
          items:
            $ref: '#/components/schemas/PolicySample'
    StreamFrame:
      description: One WebSocket text frame of `/v1/agents/{id}/stream`.
      oneOf:
        - $ref: '#/components/schemas/TickFrame'
        - $ref: '#/components/schemas/DecisionFrame'
        - $ref: '#/components/schemas/EpisodeFrame'
        - $ref: '#/components/schemas/EpisodesFrame'
        - $ref: '#/components/schemas/PrioritiesFrame'
        - $ref: '#/components/schemas/RunFrame'
        - $ref: '#/components/schemas/LinkFrame'
      discriminator:
        propertyName: type
        mapping:
          tick: '#/components/schemas/TickFrame'
          decision: '#/components/schemas/DecisionFrame'
          episode: '#/components/schemas/EpisodeFrame'
          episodes: '#/components/schemas/EpisodesFrame'
          priorities: '#/components/schemas/PrioritiesFrame'
          run: '#/components/schemas/RunFrame'
          link: '#/components/schemas/LinkFrame'
    Pose:
      type: object
      required: [x, y, heading]
      properties:
        x:
          type: number
          description: m
        y:
          type: number
          description: m
        heading:
          type: number
          description: deg, 0 = east, counter-clockwise
    TickEnemy:
      type: object
      required: [x, y]
      properties:
        x:
          type: number
        y:
          type: number
        fire_range:
          type: number
        in_range:
          type: boolean
          description: The robot is within this enemy's fire range.
    TickFrame:
      type: object
      additionalProperties: false
      description: |
        The world after a control tick. `world` says which: the simulator adds
        `speed_factor`, `shots`, `hits` and each enemy's `fire_range` and `in_range`; a robot
        shows the enemies it detects (`x`, `y`) and `paused` (odometry is stale: the robot is
        stopped and the episode's clock with it); both have `pose`, `health` and `enemies`.
        A symbolic world has no pose: it shows its `domain`, the conditions, the running
        module and when each goal was `achieved`.
      required: [type, agent_id, wall_time, episode, time, world, conditions, behaviour]
      properties:
        type:
          type: string
          enum: [tick]
        agent_id:
          type: integer
          format: int64
        wall_time:
          type: number
          description: Seconds since the Unix epoch when the frame left the agent host (for latency).
        episode:
          type: integer
          minimum: 0
          description: The index of the running episode.
        time:
          type: number
          description: s of the episode (simulated time, or the robot's time without pauses)
        world:
          type: string
          enum: [sim, robot, symbolic]
        domain:
          type: string
          description: symbolic only, the world's name
        achieved:
          type: object
          description: symbolic only, goal name to the time (s) it was first achieved, null until then.
          additionalProperties:
            type: number
            nullable: true
        pose:
          $ref: '#/components/schemas/Pose'
        health:
          type: number
        speed_factor:
          type: number
        enemies:
          type: array
          items:
            $ref: '#/components/schemas/TickEnemy'
        conditions:
          type: object
          description: Condition name to its truth value.
          additionalProperties:
            type: boolean
        readings:
          type: object
          description: |
            Sensor name to its reading, every sensor the world provides (the simulator's and a
            robot's: enemy_distance m, in_fire_range 0 or 1, health, target_distance m, time_left
            s; on a robot the nearest enemy is the nearest detected, 1000000 with none in sight;
            a symbolic world's: its quantities);
            a continuous condition's truth is its reading through its activator (docs/algorithm.md §6).
          additionalProperties:
            type: number
        behaviour:
          type: string
          nullable: true
          description: The running behaviour (module), null before the first decision.
        shots:
          type: integer
          minimum: 0
          description: Shots fired at the robot so far this episode.
        hits:
          type: integer
          minimum: 0
          description: Shots that hit.
        paused:
          type: boolean
          description: A robot's episode paused on stale odometry (or, binding a network, a stale signal).
        ages:
          type: object
          description: A robot binding a network, each bound signal's age in s (null before its first reading).
          additionalProperties:
            type: number
            nullable: true
        action:
          type: object
          nullable: true
          description: 'A robot binding a network, the running (or last) goal: `module`, `kind` (action, actionlib, service, topic), `action` (its action, namespace, service or topic), `state` (sent, accepted, canceling, finished, failed, lost), `feedbacks`, and `status` once finished (succeeded, canceled, aborted).'
      example:
        type: tick
        agent_id: 1
        wall_time: 1797206400.125
        episode: 201
        time: 3.45
        world: sim
        pose: {x: 8.6, y: 0.0, heading: 0.0}
        health: 1.0
        speed_factor: 1.0
        enemies:
          - x: 10
            y: 0
            fire_range: 6.0
            in_range: true
        conditions:
          AtTarget: false
          Enemy: true
        readings: {enemy_distance: 1.4, in_fire_range: 1, health: 1.0, target_distance: 11.4, time_left: 56.55}
        behaviour: GoToTarget
        shots: 1
        hits: 0
    DecisionFrame:
      type: object
      required: [type, agent_id, wall_time, episode, time, state, activation, module, explored, executable, threshold]
      properties:
        type:
          type: string
          enum: [decision]
        agent_id:
          type: integer
          format: int64
        wall_time:
          type: number
          description: Seconds since the Unix epoch when the frame left the agent host (for latency).
        episode:
          type: integer
          minimum: 0
        time:
          type: number
        state:
          $ref: '#/components/schemas/State'
        activation:
          type: object
          description: |
            Module name to number: for SAN-RL every module's activation in the cycle that
            selected (before the winner's reset); for the Q-learning baseline the state's
            Q-values.
          additionalProperties:
            type: number
        module:
          $ref: '#/components/schemas/Name'
        explored:
          type: boolean
          description: True when ε-greedy exploration replaced the greedy choice.
        executable:
          type: boolean
          description: Whether the chosen module is executable (always true for SAN-RL).
        threshold:
          type: number
          nullable: true
          description: |
            SAN-RL's threshold θ when the module was selected (θ decays while no executable
            module reaches it); null for the Q-learning baseline.
    EpisodeFrame:
      type: object
      required: [type, agent_id, wall_time, episode, run_id, mode, reward, components, outcome, duration, decisions, priorities]
      properties:
        type:
          type: string
          enum: [episode]
        agent_id:
          type: integer
          format: int64
        wall_time:
          type: number
          description: Seconds since the Unix epoch when the frame left the agent host (for latency).
        episode:
          type: integer
          minimum: 0
          description: The stored episode's index.
        run_id:
          type: integer
          format: int64
        mode:
          $ref: '#/components/schemas/Mode'
        reward:
          type: number
        components:
          $ref: '#/components/schemas/Components'
        outcome:
          $ref: '#/components/schemas/Outcome'
        duration:
          type: number
        decisions:
          type: integer
          minimum: 0
        priorities:
          $ref: '#/components/schemas/Priorities'
    EpisodesFrame:
      type: object
      additionalProperties: false
      description: |
        Stored episodes of one run, summed: what a client with `episode_hz` > 0 gets instead
        of one `episode` frame each. The episodes are `first` to `last`, `count` of them.
      required: [type, agent_id, wall_time, run_id, first, last, count, reward, components, outcomes, modes, last_episode]
      properties:
        type:
          type: string
          enum: [episodes]
        agent_id:
          type: integer
          format: int64
        wall_time:
          type: number
          description: Seconds since the Unix epoch when the last episode's frame left the agent host.
        run_id:
          type: integer
          format: int64
        first:
          type: integer
          minimum: 0
          description: The first episode's index.
        last:
          type: integer
          minimum: 0
          description: The last episode's index.
        count:
          type: integer
          minimum: 1
        reward:
          type: object
          additionalProperties: false
          required: [mean, min, max]
          properties:
            mean:
              type: number
            min:
              type: number
            max:
              type: number
        components:
          type: object
          description: Goal name to the mean of that component of the reward.
          additionalProperties:
            type: number
        outcomes:
          type: object
          description: Outcome to the number of episodes that ended so.
          additionalProperties:
            type: integer
            minimum: 1
        modes:
          type: object
          description: Mode (`train`, `test`) to its number of episodes.
          additionalProperties:
            type: integer
            minimum: 1
        last_episode:
          $ref: '#/components/schemas/EpisodeFrame'
      example:
        type: episodes
        agent_id: 1
        wall_time: 1797206400.125
        run_id: 3
        first: 1200
        last: 1799
        count: 600
        reward:
          mean: -0.231
          min: -1.0
          max: -0.118
        components:
          reach_target: -0.152
          stay_safe: -0.079
        outcomes:
          reached: 571
          dead: 29
        modes:
          train: 600
        last_episode:
          type: episode
          agent_id: 1
          wall_time: 1797206400.125
          episode: 1799
          run_id: 3
          mode: train
          reward: -0.21
          components:
            reach_target: -0.14
            stay_safe: -0.07
          outcome: reached
          duration: 9.8
          decisions: 2
          priorities:
            reach_target: 1.0
            stay_safe: 1.0
    PrioritiesFrame:
      type: object
      required: [type, agent_id, wall_time, priorities]
      properties:
        type:
          type: string
          enum: [priorities]
        agent_id:
          type: integer
          format: int64
        wall_time:
          type: number
          description: Seconds since the Unix epoch when the frame left the agent host (for latency).
        priorities:
          $ref: '#/components/schemas/Priorities'
    RunFrame:
      type: object
      required: [type, agent_id, wall_time, run]
      properties:
        type:
          type: string
          enum: [run]
        agent_id:
          type: integer
          format: int64
        wall_time:
          type: number
          description: Seconds since the Unix epoch when the frame left the agent host (for latency).
        run:
          $ref: '#/components/schemas/Run'
    LinkFrame:
      type: object
      required: [type, agent_id, wall_time, url, state, error, connects, since]
      properties:
        type:
          type: string
          enum: [link]
        agent_id:
          type: integer
          format: int64
        wall_time:
          type: number
          description: Seconds since the Unix epoch when the frame left the agent host (for latency).
        url:
          type: string
        state:
          type: string
          enum: [connecting, connected, disconnected, closed]
        error:
          type: string
        connects:
          type: integer
          minimum: 0
        since:
          type: number
      example:
        type: link
        agent_id: 2
        wall_time: 1797206400.5
        url: ws://192.0.2.10:9090
        state: disconnected
        error: closed by the robot
        connects: 1
        since: 1797206400.5
