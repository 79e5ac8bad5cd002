// The Run and Cancel buttons and the progress bar: submits the morph job, follows it over its
// WebSocket stream (JobStream), hands the decoded patch frames to the morph player, and after
// `done` sends tangent edits as trajectory updates (PUT trajectories), whose new revision comes
// over the same (follow) stream. Emits
//   'submitting' ()  — a job is about to be submitted (the inputs were complete)
//   'job' ( job )    — the job shown is now `job` (submitted, finished or reopened); null: none
// A finished job can be reopened (openJob: its result.drc, no stream); the Jobs list under Morph
// offers every finished job the server keeps (GET /jobs). A finished job's stats.quality is shown
// under the progress bar, with a warning when the morph collapses or flips triangles.

import { ApiError } from '../api/ApiClient.js';
import { Emitter } from '../app/Emitter.js';
import { $, guarded } from '../app/dom.js';
import { PAYLOAD_DECODE_REQUEST } from '../morph/MorphPatches.js';
import { INTERPOLATIONS, jobInterpolation, jobQuality, qualityAdvice, qualityLine, qualityTitle } from './MorphOptions.js';
import { JobStream } from '../stream/JobStream.js';
import { StreamFrameParser, FRAME_KIND_DRACO_PATCH } from '../stream/StreamFrameParser.js';

export class JobController extends Emitter {

	/**
	 * @param api          the ApiClient
	 * @param decoder      decodes Draco payloads off the main thread (decodeAsync( bytes, request ))
	 * @param net          the job's inputs: { inputs(), trajectories(), featureEnds() } (the NetEditor)
	 * @param player       where the frames go: { reset(), showFrame( frame, decoded ), frame( direction ),
	 *                     showResult( href, featureEnds ), setDownloadHref( href ), patchCount, faceCount,
	 *                     easingText } (the MorphPlayer)
	 * @param viewDirection () => the direction view A looks from (the first patch is framed from
	 *                     there), or null
	 * @param report       { info( text ), error( e ), clear() }: messages on the page
	 * @param createStream ( url ) => a JobStream (tests pass one over a fake socket)
	 * @param jobFields    () => the job request's option fields ({ interpolation, pose_scale, ... },
	 *                     MorphOptions.requestFields)
	 */
	constructor( { api, decoder, net, player, viewDirection, report, createStream = ( url ) => new JobStream( url ), meshName = ( id ) => id.slice( 0, 8 ), jobFields = () => ( {} ) } ) {

		super();
		this.api = api;
		this.decoder = decoder;
		this.net = net;
		this.player = player;
		this.viewDirection = viewDirection;
		this.report = report;
		this.createStream = createStream;
		this.meshName = meshName;
		this.jobFields = jobFields;
		this.asked = null; // the option fields the shown job was submitted with
		this.jobList = []; // finished jobs from GET /jobs
		this.job = null; // the newest job record (from the submit, the stream or a PUT)
		this.stream = null;
		this.events = []; // stream events seen (for tests and debugging)
		this.trajectoryFramesFrom = undefined; // 'stream' or 'result.drc': where the last update's frames came from
		this.lastTrajectoryUpdateMs = undefined;
		this._pendingFrames = undefined; // the decode queue: resolves when every frame so far is shown
		this._revisionWaiters = [];

	}

	async runJob() {

		// Run's own messages go; the decomposition's (and its warnings) stay.
		this.report.clearScopes( [ 'job' ] );
		const inputs = this.net.inputs();
		if ( ! inputs ) return null;
		this.emit( 'submitting' );
		this.forget();
		this._setProgress( 0, 'submitting' );
		const fields = this.jobFields();
		try {

			this.job = await this.api.submitJob( inputs.a, inputs.b, inputs.net, fields );
			this.asked = fields;

		} catch ( e ) {

			this._setProgress( 0, 'failed' );
			this.player.reset( 'the job was refused: see the message' );
			this.report.error( e, 'job' );
			return null;

		}

		$( 'cancel-job' ).disabled = false;
		this._setProgress( 0, this.job.state );
		this.emit( 'job', this.job );
		this._follow( this.job.id );
		return this.job;

	}

	/** Drops the job shown (its stream, its morph): after a mesh change, before a new job. */
	forget() {

		if ( this.stream ) this.stream.dispose();
		this.stream = null;
		const had = this.job;
		this.job = null;
		this.asked = null;
		this._revisionWaiters = [];
		this.player.reset();
		$( 'cancel-job' ).disabled = true;
		this._setProgress( 0, 'idle' );
		this.showQuality( null );
		if ( had ) this.emit( 'job', null );

	}

	/** Shows finished job `job` (a record) again: its result.drc frames, playback on. */
	async openJob( job ) {

		if ( job.state !== 'done' ) throw new Error( 'Job ' + job.id.slice( 0, 8 ) + ' is ' + job.state + ': only finished jobs can be opened.' );
		this.forget();
		this.job = job;
		this._setProgress( 1, 'loading job ' + job.id.slice( 0, 8 ) + '…' );
		const frames = new StreamFrameParser().parseAll( await this.api.getResultDrc( job.id, job.revision || undefined ) );
		if ( this.job !== job ) return null; // another job came meanwhile
		await Promise.all( frames.filter( ( f ) => f.kind === FRAME_KIND_DRACO_PATCH ).map( ( f ) => this._addFrame( f ) ) );
		await this._pendingFrames;
		if ( this.job !== job ) return null;
		this.player.frame( this.viewDirection() );
		this._setProgress( 1, 'done · ' + this.player.patchCount + ' patches' );
		this._onJobDone();
		this.emit( 'job', job );
		return job;

	}

	/** Fills the Jobs list with the finished jobs the server keeps (newest first). */
	async refreshJobList() {

		const jobs = await this.api.listJobs();
		this.jobList = jobs.filter( ( j ) => j.state === 'done' );
		const sel = $( 'job-list' );
		sel.textContent = '';
		const none = document.createElement( 'option' );
		none.value = '';
		none.textContent = this.jobList.length ? '— finished jobs (' + this.jobList.length + ') —' : '— no finished jobs —';
		sel.appendChild( none );
		for ( const j of this.jobList ) {

			const o = document.createElement( 'option' );
			o.value = j.id;
			o.textContent = String( j.created_at || '' ).replace( 'T', ' ' ).slice( 5, 16 ) + ' · ' + this.meshName( j.mesh_a ) + ' → ' + this.meshName( j.mesh_b ) + ' · ' + ( j.patches && j.patches.total ) + ' patches' + ( j.revision > 1 ? ' · r' + j.revision : '' );
			sel.appendChild( o );

		}

		sel.value = this.job && this.jobList.some( ( j ) => j.id === this.job.id ) ? this.job.id : '';
		return this.jobList;

	}

	async cancelJob() {

		if ( ! this.job ) return;
		try {

			await this.api.cancelJob( this.job.id );
			this.report.info( 'Cancel requested.', 'job' );

		} catch ( e ) {

			this.report.error( e, 'job' );

		}

	}

	/** PUT the trajectories; then fetch the new revision's frames and swap them in. */
	async pushTrajectories() {

		if ( ! this.job || this.job.state !== 'done' ) return null;
		const body = { trajectories: this.net.trajectories(), options: { easing: this.player.easingText } };
		const started = performance.now();
		const job = await this.api.putTrajectories( this.job.id, body );
		this.job = job;
		// A follow stream brings the new revision's frames itself (the server sends them before it
		// answers the PUT, on another connection, so they may still be on their way); otherwise,
		// or when they do not come, fetch the revision's result.drc.
		this.trajectoryFramesFrom = 'stream';
		if ( ! await this._streamRevision( job.id, job.revision, 5000 ) ) {

			this.trajectoryFramesFrom = 'result.drc';
			const frames = new StreamFrameParser().parseAll( await this.api.getResultDrc( job.id, job.revision ) );
			await Promise.all( frames.map( ( f ) => this._addFrame( f ) ) );

		}

		await this._pendingFrames;
		this.player.setDownloadHref( this.api.resultGlbUrl( job.id ) + '?revision=' + job.revision );
		this.lastTrajectoryUpdateMs = performance.now() - started;
		this.report.clearScopes( [ 'trajectory' ] );
		this.report.info( 'Trajectories updated (revision ' + job.revision + ', ' + this.lastTrajectoryUpdateMs.toFixed( 0 ) + ' ms round trip).', 'trajectory' );
		this.showQuality( job );
		this.emit( 'job', job );
		return job;

	}

	// ---- the stream -----------------------------------------------------------------------

	_follow( jobId ) {

		const stream = this.createStream( this.api.streamUrl( jobId ) );
		stream.jobId = jobId;
		this.stream = stream;
		let framed = false;
		stream.on( 'hello', ( e ) => {

			this.events.push( e );
			this.job = e.job;

		} ).on( 'progress', ( e ) => {

			this.events.push( e );
			this._setProgress( e.job_progress !== undefined ? e.job_progress : e.progress, e.stage + ' ' + Math.round( 100 * e.progress ) + '%' );

		} ).on( 'patch', ( e ) => {

			this.events.push( e );

		} ).on( 'frame', ( frame ) => {

			if ( frame.kind !== FRAME_KIND_DRACO_PATCH ) return;
			this._addFrame( frame ).then( () => {

				if ( ! framed ) {

					framed = true;
					// First patch: look from where view A looks; done frames the whole mesh again.
					this.player.frame( this.viewDirection() );

				}

			} );

		} ).on( 'done', async ( e ) => {

			this.events.push( e );
			this.job = e.job;
			$( 'cancel-job' ).disabled = true;
			this._setProgress( 1, 'done · decoding patches' );
			await this._pendingFrames;
			if ( this.stream !== stream ) return; // forgotten meanwhile
			this._setProgress( 1, 'done · ' + this.player.patchCount + ' patches' );
			this._onJobDone();
			this.emit( 'job', this.job );

		} ).on( 'revision', ( e ) => {

			// A trajectory update: its frames came before this event and are queued.
			this.events.push( e );
			for ( const w of this._revisionWaiters.slice() ) if ( e.revision >= w.revision ) w.done( true );

		} ).on( 'failed', ( e ) => {

			this.events.push( e );
			this.job = e.job;
			$( 'cancel-job' ).disabled = true;
			this._setProgress( 0, 'failed' );
			this.player.reset( 'the job failed: see the message' );
			this.report.error( new ApiError( 422, e.error.code, e.error.message, e.error.details ), 'job' );

		} ).on( 'canceled', ( e ) => {

			this.events.push( e );
			this.job = e.job;
			$( 'cancel-job' ).disabled = true;
			this._setProgress( 0, 'canceled' );
			// The partly streamed morph cannot be played: drop it rather than leave it half there.
			this.player.reset( 'job canceled: Run again for a morph' );
			this.report.clearScopes( [ 'job' ] );
			this.report.info( 'Job canceled; its partial morph was dropped.', 'job' );

		} ).on( 'error', ( e ) => this.report.error( e, 'job' ) );
		stream.open();

	}

	_addFrame( frame ) {

		// Decode in the worker; keep frames in order so a newer revision always lands last.
		const prev = this._pendingFrames || Promise.resolve();
		const payload = frame.payload.slice();
		this._pendingFrames = prev.then( async () => {

			try {

				const decoded = await this.decoder.decodeAsync( payload, PAYLOAD_DECODE_REQUEST );
				if ( this._forgotten( frame ) ) return;
				this.player.showFrame( frame, decoded );

			} catch ( e ) {

				this.report.error( e );

			}

		} );
		return this._pendingFrames;

	}

	/** Whether a frame decoded after its job was dropped (forget) belongs to no shown job. */
	_forgotten( frame ) {

		return ! this.job || ( frame.jobId !== undefined && frame.jobId !== this.job.id );

	}

	_onJobDone() {

		this.player.showResult( this.api.resultGlbUrl( this.job.id ) + ( this.job.revision ? '?revision=' + this.job.revision : '' ), this.net.featureEnds() );
		const mode = this.interpolation();
		const named = mode && INTERPOLATIONS[ mode ] ? ' (' + INTERPOLATIONS[ mode ].name + ')' : '';
		this.report.info( 'Morph ready' + named + ': ' + this.player.faceCount + ' merged triangles in ' + this.player.patchCount + ' patches. Play, scrub the timeline or drag the green tangent handles.', 'job' );
		this.showQuality( this.job );

	}

	/** The interpolation of the job shown (what its stats say, else what was asked), or null. */
	interpolation() {

		return jobInterpolation( this.job, this.asked ? this.asked.interpolation : null );

	}

	/**
	 * The quality line under the progress bar from `job`'s stats.quality ("volume kept ≥ 83% · 0
	 * flipped triangles"), and a warning suggesting another interpolation when the morph collapses
	 * (volume_ratio_min < 0.5) or flips triangles; null or a job without stats clears them.
	 */
	showQuality( job ) {

		this.report.clearScopes( [ 'quality' ] );
		const el = $( 'quality' );
		const quality = jobQuality( job );
		const mode = job ? this.interpolation() : null;
		el.textContent = qualityLine( quality ) || '';
		el.title = qualityTitle( quality, mode );
		const advice = qualityAdvice( quality, mode );
		if ( advice ) {

			el.classList.add( 'warn' );
			this.report.warn( advice, 'quality' );

		} else el.classList.remove( 'warn' );

		return quality;

	}

	/**
	 * Resolves true once the open follow stream of job `jobId` has announced revision `revision`
	 * (its frames are then queued in _addFrame), false when there is no such stream or it does
	 * not come within `ms`.
	 */
	_streamRevision( jobId, revision, ms ) {

		const stream = this.stream;
		if ( ! stream || ! stream.followed || stream.jobId !== jobId ) return Promise.resolve( false );
		if ( stream.revision !== null && stream.revision >= revision ) return Promise.resolve( true );
		return new Promise( ( resolve ) => {

			const timer = setTimeout( () => done( false ), ms );
			const done = ( ok ) => {

				clearTimeout( timer );
				this._revisionWaiters = this._revisionWaiters.filter( ( w ) => w !== waiter );
				resolve( ok );

			};

			const waiter = { revision, done };
			this._revisionWaiters = this._revisionWaiters.concat( [ waiter ] );

		} );

	}

	_setProgress( fraction, label ) {

		$( 'progress-bar' ).style.width = ( 100 * Math.max( 0, Math.min( 1, fraction ) ) ).toFixed( 1 ) + '%';
		$( 'progress-label' ).textContent = label;

	}

	// ---- controls -------------------------------------------------------------------------

	/** Listens to the Run and Cancel buttons. */
	bindControls() {

		const guard = guarded( ( e ) => this.report.error( e ) );
		$( 'run-job' ).addEventListener( 'click', guard( () => this.runJob() ) );
		$( 'cancel-job' ).addEventListener( 'click', guard( () => this.cancelJob() ) );
		$( 'job-list' ).addEventListener( 'focus', () => this.refreshJobList().catch( ( e ) => this.report.error( e, 'job' ) ) );
		return this;

	}

}
