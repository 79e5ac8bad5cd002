// The page: wires the API, the three viewports and the page's four parts together —
//   MeshLibrary   (Meshes: stored meshes, uploads, A and B)          src/meshes/
//   NetEditor     (Feature net: picks, chains, feature file, patches) src/features/
//   JobController (Run/Cancel, progress, the job's stream)            src/jobs/
//   MorphOptions  (the interpolation chosen before Run)               src/jobs/
//   MorphPlayer   (the morph view, timeline, tangents, download)      src/morph/
// The parts do not know each other; App hands each the few functions of another it needs and
// connects their events. Exposed as window.polymorph for the end-to-end tests (the getters below
// keep the names those tests read).

import { DracoWorkerDecoder } from '../draco/DracoWorkerDecoder.js';
import { ApiClient } from '../api/ApiClient.js';
import { NetEditor } from '../features/NetEditor.js';
import { JobController } from '../jobs/JobController.js';
import { MorphOptions } from '../jobs/MorphOptions.js';
import { MeshLibrary } from '../meshes/MeshLibrary.js';
import { MorphPlayer } from '../morph/MorphPlayer.js';
import { GeometryLoader } from '../view/GeometryLoader.js';
import { Viewport } from '../view/Viewport.js';
import { SessionStore } from '../session/SessionStore.js';
import { $, guarded } from './dom.js';
import { Messages, errorText } from './Messages.js';
import { namedElements } from './namedElements.js';

export class App {

	constructor( { baseUrl = '', token = null, storage = undefined } = {} ) {

		this.api = new ApiClient( baseUrl ).setToken( token );
		this.decoder = new DracoWorkerDecoder().setWorkerLimit( 2 );
		this.geometryLoader = new GeometryLoader().setDracoDecoder( this.decoder );
		this.messages = new Messages( $( 'messages' ) );
		this.viewA = new Viewport( $( 'view-a' ), { name: 'a' } );
		this.viewB = new Viewport( $( 'view-b' ), { name: 'b' } );
		this.viewMorph = new Viewport( $( 'view-morph' ), { name: 'morph', background: 0x181b20 } );
		this.viewA.link( this.viewB ).setLinkEnabled( true );
		this.views = { a: this.viewA, b: this.viewB };
		this.consoleErrors = [];
		this.sessionStore = new SessionStore( storage );
		this._restoring = false; // while the last session is put back: no session writes
		const report = {
			info: ( text, scope ) => this.info( text, scope ),
			warn: ( text, scope ) => this.warn( text, scope ),
			error: ( e, scope ) => this.error( e, scope ),
			clear: () => this.messages.clear(),
			clearScopes: ( scopes ) => this.messages.clearScopes( scopes ),
		};

		this.library = new MeshLibrary( { api: this.api, geometryLoader: this.geometryLoader, views: this.views, report, confirmChange: ( side ) => this.confirmMeshChange( side ) } );
		this.netEditor = new NetEditor( { api: this.api, views: this.views, meshId: ( side ) => this.library.meshId( side ), meshRecord: ( side ) => this.library.selected[ side ], report } );
		this.netEditor.onLoadFile = ( text ) => this.loadFeatures( text );
		this.player = new MorphPlayer( { view: this.viewMorph, api: this.api, job: () => this.jobs.job, report } );
		this.morphOptions = new MorphOptions( this.sessionStore.state.morph );
		this.jobs = new JobController( {
			jobFields: () => this.morphOptions.requestFields(),
			api: this.api,
			decoder: this.decoder,
			net: this.netEditor,
			player: this.player,
			viewDirection: () => ( this.viewA.surface ? this.viewA.viewDirection().toArray() : null ),
			report,
			meshName: ( id ) => {

				const m = this.library.meshes.find( ( r ) => r.id === id );
				return m ? m.name : id.slice( 0, 8 );

			},
		} );

		// A new mesh on one side: the previews and decomposition drawn for the old one go (the net
		// and the morph went before, in confirmMeshChange); a genus mismatch is said at once.
		this.library.on( 'shown', ( side, record ) => {

			this.netEditor.meshChanged( side );
			this._checkGenus();
			this._save( { meshes: { [ side ]: record.id } } );

		} );
		this.netEditor.on( 'change', ( what ) => {

			// An edit makes the messages about the old net stale (and the decomposition is gone).
			if ( what !== 'trajectory' ) this.messages.clearScopes( [ 'net', 'decompose' ] );
			if ( what !== 'trajectory' ) this.messages.clearScopes( [ 'job' ], [ 'error' ] );
			this._save( { net: this.netEditor.net.toJSON(), mode: this.netEditor.session.mode } );

		} );
		this.jobs.on( 'submitting', () => this.netEditor.resetHighlight() );
		this.jobs.on( 'job', ( job ) => {

			this._save( { job: job ? job.id : null } );
			if ( job && job.state === 'done' ) this.jobs.refreshJobList().catch( () => {} );

		} );
		this.player.on( 'tangents', ( feature, t ) => this.onTangentsChanged( feature, t ) );
		this.player.on( 'easing', () => this.onEasingChanged() );
		this.morphOptions.on( 'change', ( value ) => this._save( { morph: value } ) );

		this.library.bindControls();
		this.netEditor.bindControls();
		this.jobs.bindControls();
		this.player.bindControls();
		this.morphOptions.bindControls();
		const guard = guarded( ( e ) => this.error( e, 'job' ) );
		$( 'open-job' ).addEventListener( 'click', guard( () => this.openJob( $( 'job-list' ).value ) ) );
		$( 'job-list' ).addEventListener( 'change', guard( () => {

			$( 'open-job' ).disabled = ! $( 'job-list' ).value;

		} ) );
		this._bindKeys();
		this._step = - 1;
		this._lastFrameTime = performance.now();
		requestAnimationFrame( ( t ) => this._loop( t ) );

	}

	/**
	 * Shows the stored meshes and puts back the last session (localStorage): the meshes chosen
	 * as A and B, the feature net and picking mode, the last finished job.
	 */
	async start() {

		const kept = this.sessionStore.state;
		this._restoring = true;
		try {

			await this.library.showStored( kept.meshes );
			const same = kept.meshes.a === this.library.meshId( 'a' ) && kept.meshes.b === this.library.meshId( 'b' );
			if ( same && kept.net && kept.net.features.length ) {

				if ( this.netEditor.restore( kept.net, kept.mode ) ) this.info( 'Restored the last session: ' + this.net.features.length + ' features, ' + this.net.edges().length + ' chains.', 'net' );

			} else if ( kept.mode ) this.netEditor.setMode( kept.mode );
			this.netEditor.redraw();
			if ( same && kept.job ) {

				try {

					const job = await this.api.getJob( kept.job );
					if ( job.state === 'done' && job.mesh_a === this.library.meshId( 'a' ) && job.mesh_b === this.library.meshId( 'b' ) ) await this.jobs.openJob( job );

				} catch ( e ) {

					// the job is gone (another server, or its data dir was cleared): start without it
				}

			}

		} catch ( e ) {

			this.error( e );

		} finally {

			this._restoring = false;

		}

		this._save( { meshes: { a: this.library.meshId( 'a' ), b: this.library.meshId( 'b' ) }, net: this.net.toJSON(), mode: this.netEditor.session.mode, job: this.jobs.job ? this.jobs.job.id : null, morph: { ...this.morphOptions.value } } );
		this.jobs.refreshJobList().catch( ( e ) => this.error( e, 'job' ) );
		return this;

	}

	/**
	 * Mesh `side` is about to be replaced by a person (a select or an upload): a net with features
	 * goes only after a confirm (window.confirm); the morph of the old meshes goes too. Returns
	 * whether to go on.
	 */
	confirmMeshChange( side ) {

		const n = this.net.features.length;
		if ( n && ! window.confirm( 'Changing mesh ' + side.toUpperCase() + ' clears the feature net (' + n + ' feature' + ( n > 1 ? 's' : '' ) + ') and the morph shown. Go on?' ) ) {

			this.info( 'Kept mesh ' + side.toUpperCase() + ' and the net.', 'mesh' );
			return false;

		}

		this.messages.clearScopes( [ 'net', 'decompose', 'job', 'trajectory' ] );
		this.netEditor.clear();
		this.jobs.forget();
		return true;

	}

	/** Opens finished job `id` from the Jobs list: its meshes become A and B (after a confirm when a net would go). */
	async openJob( id ) {

		if ( ! id ) return null;
		const job = await this.api.getJob( id );
		const other = job.mesh_a !== this.library.meshId( 'a' ) || job.mesh_b !== this.library.meshId( 'b' );
		if ( other ) {

			const n = this.net.features.length;
			if ( n && ! window.confirm( 'This job morphs other meshes: opening it clears the feature net (' + n + ' features). Go on?' ) ) return null;
			this.netEditor.clear();
			this.jobs.forget();
			await Promise.all( [ this.library.select( 'a', job.mesh_a ), this.library.select( 'b', job.mesh_b ) ] );
			this.info( 'Opened job ' + job.id.slice( 0, 8 ) + ' (its feature net is not stored with it: the tangent handles need it).', 'job' );

		}

		return this.jobs.openJob( job );

	}

	_save( patch ) {

		if ( ! this._restoring ) this.sessionStore.update( patch );

	}

	/** Says at once when A and B differ in genus (Decompose would refuse them). */
	_checkGenus() {

		this.messages.clearScopes( [ 'genus' ] );
		const a = this.library.selected.a, b = this.library.selected.b;
		if ( a && b && a.genus !== b.genus ) this.warn( 'A (' + a.name + ') has genus ' + a.genus + ', B (' + b.name + ') genus ' + b.genus + ': meshes of different genus cannot be morphed. Choose two of the same genus.', 'genus' );
		this.netEditor.renderGuidance();

	}

	// ---- what the parts hold, under the names the page has always had ---------------------

	get mesh() {

		return this.library.selected;

	}

	get meshes() {

		return this.library.meshes;

	}

	get net() {

		return this.netEditor.net;

	}

	get session() {

		return this.netEditor.session;

	}

	get suggestions() {

		return this.netEditor.suggestions;

	}

	get decomposition() {

		return this.netEditor.decomposition;

	}

	get highlight() {

		return this.netEditor.highlight;

	}

	get job() {

		return this.jobs.job;

	}

	get stream() {

		return this.jobs.stream;

	}

	get events() {

		return this.jobs.events;

	}

	get trajectoryFramesFrom() {

		return this.jobs.trajectoryFramesFrom;

	}

	get lastTrajectoryUpdateMs() {

		return this.jobs.lastTrajectoryUpdateMs;

	}

	get morph() {

		return this.player.morph;

	}

	get handles() {

		return this.player.handles;

	}

	get playback() {

		return this.player.playback;

	}

	// ---- actions (for the console and the tests) ------------------------------------------

	refreshMeshes() {

		return this.library.refresh();

	}

	upload( side, file ) {

		return this.library.upload( side, file );

	}

	selectMesh( side, id ) {

		return this.library.select( side, id );

	}

	setLinkCameras( on ) {

		this.library.setLinkCameras( on );
		return this;

	}

	setMode( mode ) {

		this.netEditor.setMode( mode );
		return this;

	}

	setTool( tool ) {

		this.netEditor.setTool( tool );
		return this;

	}

	onPick( side, pick ) {

		this.netEditor.pick( side, pick );

	}

	finishChain() {

		this.netEditor.finishChain();

	}

	/** Suggested pairs from the server, shown as ghosts (see NetEditor.suggest). */
	suggestPairs( count ) {

		return this.netEditor.suggest( count );

	}

	acceptSuggestion( id ) {

		return this.netEditor.acceptSuggestion( id );

	}

	undo() {

		return this.netEditor.undo();

	}

	clearNet() {

		this.netEditor.clear();

	}

	saveFeatures() {

		return this.netEditor.save();

	}

	/**
	 * Loads a feature file. A file saved by the page names its meshes ("meshes": { a: { id, name },
	 * b }): when they are stored and not the ones shown, the page offers to select them first.
	 */
	async loadFeatures( text ) {

		let json;
		try {

			json = JSON.parse( text );

		} catch ( e ) {

			throw new Error( 'The feature file is not JSON: ' + e.message );

		}

		const named = json && json.meshes && typeof json.meshes === 'object' ? json.meshes : null;
		if ( named ) {

			const want = { a: named.a && named.a.id, b: named.b && named.b.id };
			const stored = ( id ) => id && this.library.meshes.some( ( m ) => m.id === id );
			const differ = [ 'a', 'b' ].filter( ( s ) => want[ s ] && want[ s ] !== this.library.meshId( s ) );
			if ( differ.length && differ.every( ( s ) => stored( want[ s ] ) ) ) {

				const names = differ.map( ( s ) => s.toUpperCase() + ' = ' + ( named[ s ].name || want[ s ] ) ).join( ', ' );
				if ( window.confirm( 'The feature file was made for ' + names + '. Select ' + ( differ.length > 1 ? 'them' : 'it' ) + '?' ) ) {

					this.jobs.forget();
					this.netEditor.net.clear();
					await Promise.all( differ.map( ( s ) => this.library.select( s, want[ s ] ) ) );

				}

			} else if ( differ.length ) this.warn( 'The feature file was made for meshes that are not stored here (' + differ.map( ( s ) => named[ s ].name || want[ s ] ).join( ', ' ) + ').', 'net' );

		}

		this.netEditor.load( json );

	}

	redrawNet() {

		this.netEditor.redraw();

	}

	previewsSettled() {

		return this.netEditor.previewsSettled();

	}

	decompose() {

		return this.netEditor.decompose();

	}

	runJob() {

		return this.jobs.runJob();

	}

	cancelJob() {

		return this.jobs.cancelJob();

	}

	/** A tangent handle was dragged: the feature's trajectory changes and the job recomputes. */
	async onTangentsChanged( feature, t ) {

		try {

			this.netEditor.setTrajectory( feature, { tangent_a: t.tangent_a, tangent_b: t.tangent_b } );
			await this.jobs.pushTrajectories();

		} catch ( e ) {

			this.error( e );

		}

	}

	pushTrajectories() {

		return this.jobs.pushTrajectories();

	}

	/**
	 * The easing was changed: a Bezier morph eases in the shader at once; a keyframed one
	 * (as-rigid-as-possible) has its timing baked into the keys, so the server re-solves it.
	 */
	async onEasingChanged() {

		if ( ! this.player.morph.keyframedCount || ! this.jobs.job || this.jobs.job.state !== 'done' ) return;
		try {

			this.info( 'Easing ' + this.player.easingText + ': the as-rigid-as-possible keyframes are solved again on the server…', 'trajectory' );
			await this.jobs.pushTrajectories();

		} catch ( e ) {

			this.error( e, 'trajectory' );

		}

	}

	/** Chooses the interpolation of the next Run: { interpolation?, poseScale?, keyframes? }. */
	setInterpolation( patch ) {

		this.morphOptions.set( typeof patch === 'string' ? { interpolation: patch } : patch );
		return this;

	}

	downloadResult() {

		return this.player.downloadResult();

	}

	setEasing( text ) {

		this.player.setEasing( text );
		return this;

	}

	setTime( t ) {

		this.player.setTime( t );
		return this;

	}

	// ---- messages -------------------------------------------------------------------------

	/** Shows a note about `scope` (see Messages); returns its element (to update or remove it). */
	info( text, scope = 'general' ) {

		return this.messages.show( text, 'info', { scope } );

	}

	warn( text, scope = 'general' ) {

		return this.messages.show( text, 'warn', { scope } );

	}

	/**
	 * Shows an error (a short line, what to do, the full text under "details"); highlights the
	 * feature, patch or chain it names; after a failed net completion marks where features lack.
	 */
	error( e, scope = 'general' ) {

		const text = errorText( e );
		this.messages.showError( e, scope );
		const named = namedElements( e );
		if ( named.feature >= 0 || named.patch >= 0 || named.chain ) this.netEditor.showNamed( named );
		if ( /cannot cut the handle|do not cut the surface into triangular patches/.test( ( e && e.message ) || '' ) ) this.netEditor.showGaps();
		console.warn( 'polymorph:', text );

	}

	/** The step of the workflow the page is at (0 meshes, 1 pick, 2 decompose, 3 run, 4 play), highlighted in the steps list. */
	currentStep() {

		if ( ! this.library.bothChosen() ) return 0;
		if ( this.jobs.job && this.jobs.job.state === 'done' ) return 4;
		if ( this.jobs.job && [ 'queued', 'running' ].includes( this.jobs.job.state ) ) return 3;
		if ( this.netEditor.decomposition ) return 3;
		return this.net.features.length >= 2 || this.net.edges().length ? 2 : 1;

	}

	// ---- internals ------------------------------------------------------------------------

	_loop( now ) {

		const dt = Math.min( 0.1, ( now - this._lastFrameTime ) / 1000 );
		this._lastFrameTime = now;
		this.player.tick( dt );
		const step = this.currentStep();
		if ( step !== this._step ) {

			this._step = step;
			document.querySelectorAll( '#steps li' ).forEach( ( li, i ) => li.classList.toggle( 'current', i === step ) );

		}

		this.viewA.render();
		this.viewB.render();
		this.viewMorph.render();
		requestAnimationFrame( ( t ) => this._loop( t ) );

	}

	_bindKeys() {

		window.addEventListener( 'keydown', ( e ) => {

			if ( e.target.tagName === 'INPUT' && e.target.type !== 'range' ) return;
			if ( e.key === ' ' && this.player.playable ) {

				e.preventDefault();
				this.player.toggle();

			} else if ( ( e.ctrlKey || e.metaKey ) && ! e.shiftKey && e.key.toLowerCase() === 'z' ) {

				e.preventDefault();
				this.netEditor.undo();

			} else if ( e.key === 'Enter' ) this.netEditor.finishChain();
			else if ( e.key === 'Escape' ) this.netEditor.cancelPending();

		} );

	}

}
