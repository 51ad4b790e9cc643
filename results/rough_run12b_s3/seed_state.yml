seed: 3
sessions: 1
last_session_seed: 3
