seed: 0
sessions: 1
last_session_seed: 0
