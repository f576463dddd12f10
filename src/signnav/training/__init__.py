"""Training START: the data side (expert and DAgger collection, the frame store, inflection weights, batches).

    from signnav.training.data import collect_expert
    from signnav.training.store import FrameStore
    from signnav.training.batches import episode_batches

    store = FrameStore("runs/frames", data="runs/lsi", split="train", sim=sim_config(width=64, crop_size=32))
    store.add(collect_expert("runs/lsi", "train", ids, store.sim, workers=2), tag="expert")
    for batch in episode_batches(store, batch_frames=2048, rng=np.random.default_rng(0), max_len=64):
        ...

Modules: :mod:`.data` (episode sequences and their collection by teacher forcing), :mod:`.dagger` (the
beta schedule and DAgger collection), :mod:`.store` (sequences on disk, loaded lazily), :mod:`.weighting`
(inflection weights), :mod:`.batches` (padded batches of whole episodes as torch tensors; the only module
here that imports torch).
"""
